-- colearn study designs (issue 14): what enrolment assigned a participant of a study (the
-- order of the conditions, within subjects; the group, between), and the participant's blocks:
-- which condition each block runs, at which position of the order, over which sets, with
-- the block's protocol values as they were at enrolment.

CREATE TABLE assignments (
    participant_id TEXT PRIMARY KEY REFERENCES participants(id) ON DELETE CASCADE,
    study TEXT NOT NULL,                 -- the study file's name
    design TEXT NOT NULL,                -- within | between
    sequence INTEGER NOT NULL,           -- the participant's number in the study (per kind), from 1
    order_index INTEGER NOT NULL,        -- row of the Latin square or fixed orders; group index; -1 random
    order_json TEXT NOT NULL,            -- the conditions in this participant's order
    learner TEXT NOT NULL,               -- fresh | carry: the robot's learner between blocks
    questionnaire_after TEXT NOT NULL,   -- block | set
    assigned_wall REAL NOT NULL
);
CREATE INDEX assignments_study ON assignments(study, sequence);

CREATE TABLE blocks (
    participant_id TEXT NOT NULL REFERENCES participants(id) ON DELETE CASCADE,
    block INTEGER NOT NULL,              -- 1.. in the participant's order
    condition TEXT NOT NULL,
    position INTEGER NOT NULL,           -- where the condition comes in the order (1 = met first)
    repetition INTEGER NOT NULL,         -- which block of this condition (1..per_condition)
    first_set INTEGER NOT NULL,          -- sets are numbered across blocks from 1
    last_set INTEGER NOT NULL,
    protocol_name TEXT NOT NULL,
    protocol_json TEXT NOT NULL,         -- every protocol value of the block
    PRIMARY KEY (participant_id, block)
);
