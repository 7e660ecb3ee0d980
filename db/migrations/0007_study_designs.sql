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

-- power by simulation (colearn study power): one simulated participant of one replication of
-- a design, with the measures of each of its blocks, kept so that a later run with more
-- replications or larger N reuses what it has. design_key hashes everything that makes the
-- runs (every condition's protocol, the blocks, the order scheme, the profile mix, the world).
CREATE TABLE power_runs (
    design_key TEXT NOT NULL,
    study TEXT NOT NULL,
    replication INTEGER NOT NULL,        -- from 1
    slot INTEGER NOT NULL,               -- the participant's place in the replication's cohort, from 1
    profile TEXT NOT NULL,
    order_json TEXT NOT NULL,
    blocks_json TEXT NOT NULL,           -- per block: condition, position, block, measures
    seconds REAL NOT NULL,               -- compute time of the run
    PRIMARY KEY (design_key, replication, slot)
);
