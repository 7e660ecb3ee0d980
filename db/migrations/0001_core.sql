-- colearn core schema: participants, their sessions, sets, episodes and steps, the robot's
-- Q-table after every episode, the resume checkpoint, notes, liability overrides, pauses and
-- the audit log. Times: *_wall are seconds since the epoch (UTC), *_mono monotonic seconds
-- of the machine that ran the study, t_* seconds of the world's clock.

CREATE TABLE participants (
    id TEXT PRIMARY KEY,                 -- pseudonymous ID (P-7K3Q); no names or contact data
    kind TEXT NOT NULL DEFAULT 'live',   -- live | simulated
    condition TEXT,
    note TEXT,
    human TEXT,                          -- simulated human profile or module:Class; NULL for a person
    world TEXT,                          -- events | pybullet | ros
    protocol_name TEXT NOT NULL,
    protocol_json TEXT NOT NULL,         -- every protocol value this participant ran with
    variant_json TEXT,                   -- sweep overrides, if any
    seed INTEGER,
    layout TEXT NOT NULL,                -- Q-table layout: phase27 | phase20 | flat112
    status TEXT NOT NULL DEFAULT 'enrolled',  -- enrolled | running | finished
    created_wall REAL NOT NULL
);

CREATE TABLE sessions (
    id INTEGER PRIMARY KEY,
    participant_id TEXT NOT NULL REFERENCES participants(id) ON DELETE CASCADE,
    started_wall REAL NOT NULL,
    started_mono REAL NOT NULL,
    ended_wall REAL,
    world TEXT NOT NULL,
    human TEXT,
    command TEXT,                        -- the command line that started it
    colearn_version TEXT NOT NULL,
    resumed INTEGER NOT NULL DEFAULT 0
);
CREATE INDEX sessions_participant ON sessions(participant_id);

CREATE TABLE sets (
    participant_id TEXT NOT NULL REFERENCES participants(id) ON DELETE CASCADE,
    set_index INTEGER NOT NULL,          -- 1..sets
    session_id INTEGER REFERENCES sessions(id) ON DELETE CASCADE,
    status TEXT NOT NULL,                -- running | finished
    set_seconds REAL NOT NULL,           -- the protocol's set length
    elapsed_s REAL NOT NULL DEFAULT 0,   -- set clock used so far (pauses excluded)
    episodes INTEGER NOT NULL DEFAULT 0,
    started_wall REAL,
    ended_wall REAL,
    PRIMARY KEY (participant_id, set_index)
);

CREATE TABLE episodes (
    participant_id TEXT NOT NULL REFERENCES participants(id) ON DELETE CASCADE,
    episode INTEGER NOT NULL,            -- from 1 per participant, across sets
    set_index INTEGER NOT NULL,
    session_id INTEGER REFERENCES sessions(id) ON DELETE CASCADE,
    outcome TEXT NOT NULL,               -- success | failure | aborted
    end_cause TEXT NOT NULL,             -- handed_over | dropped | timeout | secondary_task | aborted: ...
    score REAL,                          -- the shared score both saw: 10 + seconds left, or -10
    robot_reward REAL,                   -- the terminal reward the robot learned from
    seconds_left REAL NOT NULL,
    duration_s REAL NOT NULL,            -- episode clock used
    strategy TEXT,                       -- S1 | S2 | S3 (successes)
    liability TEXT,                      -- robot | human (failures), automatic
    epsilon_before REAL NOT NULL,
    epsilon_after REAL NOT NULL,
    n_steps INTEGER NOT NULL,
    explored_steps INTEGER NOT NULL,
    human_strategy TEXT,                 -- what a simulated human tried
    p_palm_up REAL,                      -- Q(approach, palm_up, drop) - Q(approach, palm_up, serve) after
    p_palm_down REAL,
    set_clock_start_s REAL NOT NULL,     -- set clock when the episode began (reset)
    t_reset REAL NOT NULL,               -- world clock at reset, button release, end
    t_start REAL NOT NULL,
    t_end REAL NOT NULL,
    wall_start REAL NOT NULL,
    wall_end REAL NOT NULL,
    mono_start REAL NOT NULL,
    mono_end REAL NOT NULL,
    PRIMARY KEY (participant_id, episode)
);
CREATE INDEX episodes_set ON episodes(participant_id, set_index);

CREATE TABLE steps (
    participant_id TEXT NOT NULL,
    episode INTEGER NOT NULL,
    step INTEGER NOT NULL,
    phase TEXT NOT NULL,
    state TEXT NOT NULL,
    action TEXT NOT NULL,
    reward REAL NOT NULL,
    next_phase TEXT NOT NULL,
    next_state TEXT NOT NULL,
    done INTEGER NOT NULL,
    explored INTEGER NOT NULL,
    epsilon REAL NOT NULL,
    delta REAL NOT NULL,
    t_start REAL NOT NULL,               -- episode clock seconds
    t_end REAL NOT NULL,
    hand_in_ws INTEGER NOT NULL,
    palm_up INTEGER NOT NULL,
    displaced INTEGER NOT NULL,
    partly_open INTEGER NOT NULL,
    initial INTEGER NOT NULL,
    PRIMARY KEY (participant_id, episode, step),
    FOREIGN KEY (participant_id, episode) REFERENCES episodes(participant_id, episode) ON DELETE CASCADE
);

-- the Q-table after every episode, values in the participant's layout order (see spaces.py)
CREATE TABLE qtables (
    participant_id TEXT NOT NULL,
    episode INTEGER NOT NULL,
    q_json TEXT NOT NULL,
    PRIMARY KEY (participant_id, episode),
    FOREIGN KEY (participant_id, episode) REFERENCES episodes(participant_id, episode) ON DELETE CASCADE
);

-- everything needed to continue exactly where the last committed episode left off
CREATE TABLE checkpoints (
    participant_id TEXT PRIMARY KEY REFERENCES participants(id) ON DELETE CASCADE,
    episode INTEGER NOT NULL,            -- last committed episode (0: none yet)
    set_index INTEGER NOT NULL,
    set_elapsed_s REAL NOT NULL,
    agent_json TEXT NOT NULL,            -- Q, traces, epsilon, RNG state
    world_json TEXT NOT NULL,            -- a simulated world's RNG streams and human
    updated_wall REAL NOT NULL
);

CREATE TABLE notes (
    id INTEGER PRIMARY KEY,
    participant_id TEXT NOT NULL REFERENCES participants(id) ON DELETE CASCADE,
    set_index INTEGER,
    episode INTEGER,
    at_wall REAL NOT NULL,
    at_mono REAL NOT NULL,
    text TEXT NOT NULL
);

CREATE TABLE liability_overrides (
    participant_id TEXT NOT NULL REFERENCES participants(id) ON DELETE CASCADE,
    episode INTEGER NOT NULL,
    automatic TEXT,
    override TEXT NOT NULL,              -- robot | human
    reason TEXT,
    at_wall REAL NOT NULL,
    PRIMARY KEY (participant_id, episode)
);

CREATE TABLE pauses (
    id INTEGER PRIMARY KEY,
    participant_id TEXT NOT NULL REFERENCES participants(id) ON DELETE CASCADE,
    set_index INTEGER NOT NULL,
    reason TEXT NOT NULL,                -- operator | emergency_stop | watchdog | game_disconnected
    started_wall REAL NOT NULL,
    started_mono REAL NOT NULL,
    ended_wall REAL,
    ended_mono REAL
);

-- who changed what; kept when a participant is withdrawn (no foreign key on purpose)
CREATE TABLE audit_log (
    id INTEGER PRIMARY KEY,
    at_wall REAL NOT NULL,
    participant_id TEXT,
    action TEXT NOT NULL,
    detail_json TEXT NOT NULL
);
