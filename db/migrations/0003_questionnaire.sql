-- The questionnaire after each set and the interview after the last (docs/method.md section 6).
-- Times as in 0001: *_wall seconds since the epoch (UTC), *_mono monotonic seconds of the
-- machine that took the answers.

-- Every questionnaire version that answers were given to, with its full definition (item texts,
-- subscales, reversed flags, scale labels), so stored answers stay interpretable when the file
-- in protocols/questionnaires/ changes later.
CREATE TABLE questionnaire_versions (
    version TEXT PRIMARY KEY,            -- e.g. fluency-15/2026-12-13
    name TEXT NOT NULL,                  -- fluency-15
    definition_json TEXT NOT NULL,
    first_used_wall REAL NOT NULL
);

-- One row per answered item: raw as ticked, scored with reversed items as 8 - x.
CREATE TABLE questionnaire_answers (
    participant_id TEXT NOT NULL REFERENCES participants(id) ON DELETE CASCADE,
    set_index INTEGER NOT NULL,          -- the set the answers are about (1..sets)
    item INTEGER NOT NULL,               -- 1..15, the item number of docs/method.md section 6
    raw INTEGER NOT NULL,                -- 1 strongly disagree .. 7 strongly agree
    scored INTEGER NOT NULL,             -- 8 - raw for reversed items, else raw
    questionnaire_version TEXT NOT NULL REFERENCES questionnaire_versions(version),
    source TEXT NOT NULL,                -- form (the Textual form) | paper (--answers)
    answered_wall REAL NOT NULL,
    answered_mono REAL NOT NULL,
    PRIMARY KEY (participant_id, set_index, item),
    CHECK (raw >= 1 AND scored >= 1)
);

-- The subscale means and the overall score of each answered set, computed when stored.
CREATE TABLE questionnaire_scores (
    participant_id TEXT NOT NULL REFERENCES participants(id) ON DELETE CASCADE,
    set_index INTEGER NOT NULL,
    subscale TEXT NOT NULL,              -- a subscale key, or 'overall' (mean of the subscales)
    score REAL NOT NULL,
    n_items INTEGER NOT NULL,            -- items averaged (subscales) or subscales averaged (overall)
    questionnaire_version TEXT NOT NULL REFERENCES questionnaire_versions(version),
    PRIMARY KEY (participant_id, set_index, subscale)
);

-- The experimenter's notes on each interview question, autosaved as typed.
CREATE TABLE interview_notes (
    participant_id TEXT NOT NULL REFERENCES participants(id) ON DELETE CASCADE,
    question TEXT NOT NULL,              -- Q1 | Q2 | Q3
    question_text TEXT NOT NULL,         -- the question as asked
    interview_version TEXT NOT NULL,     -- e.g. thesis-3/2026-12-13
    text TEXT NOT NULL DEFAULT '',       -- notes on the answer
    followup TEXT NOT NULL DEFAULT '',   -- follow-up questions and answers
    source TEXT NOT NULL,                -- screen | file (--from-file)
    created_wall REAL NOT NULL,
    updated_wall REAL NOT NULL,
    updated_mono REAL NOT NULL,
    PRIMARY KEY (participant_id, question)
);
