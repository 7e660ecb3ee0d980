-- colearn sweeps (issue 7): many simulated participants over protocol variants x human
-- profiles x seeds. A sweep is a named grid (its latest definition); sweep_runs is its plan,
-- one row per run (= one simulated participant, whose data lives in the core tables);
-- run_measures holds the per-run measures of docs/sweeps.md, one row per measure.

CREATE TABLE sweeps (
    name TEXT PRIMARY KEY,
    protocol_name TEXT NOT NULL,         -- the base protocol the variants override
    protocol_json TEXT NOT NULL,         -- its values
    factors_json TEXT NOT NULL,          -- {"key": [values...]} in the order given by --vary
    profiles_json TEXT NOT NULL,         -- ["trainer", ...]
    seeds_json TEXT NOT NULL,            -- [1, 2, ...]
    world TEXT NOT NULL,
    reference_json TEXT,                 -- the thesis configuration among the variants, if any
    command TEXT,
    created_wall REAL NOT NULL,
    updated_wall REAL NOT NULL
);

CREATE TABLE sweep_runs (
    sweep TEXT NOT NULL REFERENCES sweeps(name) ON DELETE CASCADE,
    participant_id TEXT NOT NULL,        -- no foreign key: a planned run has no participant yet
    variant_key TEXT NOT NULL,           -- hash of the run's full protocol values and world
    variant_label TEXT NOT NULL,         -- "lambda=0, decomposition=false" (or "base")
    variant_json TEXT NOT NULL,          -- the overrides of this variant
    profile TEXT NOT NULL,
    seed INTEGER NOT NULL,
    position INTEGER NOT NULL,           -- order in the plan
    PRIMARY KEY (sweep, participant_id)
);
CREATE INDEX sweep_runs_variant ON sweep_runs(sweep, variant_key, profile);

CREATE TABLE run_measures (
    participant_id TEXT NOT NULL REFERENCES participants(id) ON DELETE CASCADE,
    measure TEXT NOT NULL,               -- learning_pace, readaptation, final_performance, ...
    value REAL,                          -- NULL: not reached or not defined for this run
    PRIMARY KEY (participant_id, measure)
);
