-- colearn live studies (issue 8): the episode in progress, written when it begins and cleared
-- when it is committed, so that a run killed at any moment leaves a mark that `colearn run
-- --resume` turns into an aborted episode. Times as in 0001: *_wall epoch seconds, *_mono
-- monotonic seconds of the machine that ran the study.

CREATE TABLE live_episodes (
    participant_id TEXT PRIMARY KEY REFERENCES participants(id) ON DELETE CASCADE,
    episode INTEGER NOT NULL,            -- the number it would have been committed under
    set_index INTEGER NOT NULL,
    session_id INTEGER,
    stage TEXT NOT NULL,                 -- button (reset, button stage) | running (episode clock runs)
    set_clock_start_s REAL NOT NULL,     -- set clock when it began
    epsilon REAL NOT NULL,               -- the robot's epsilon when it began
    started_wall REAL NOT NULL,
    started_mono REAL NOT NULL,
    seen_wall REAL NOT NULL,             -- last time the runner updated the mark
    seen_mono REAL NOT NULL
);
