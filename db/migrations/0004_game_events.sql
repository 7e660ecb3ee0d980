-- The participant's asteroid game (issue 4): every message between the runner and the game,
-- and every connection event, one row each, as game/link.py logs them. Times: t_monotonic
-- is when the event happened on the sender's monotonic clock (the runner and the game run on
-- one machine over loopback, so they share it), t_wall the same instant in seconds since the
-- epoch (UTC). The payload's received_mono is when the runner read a game message.

CREATE TABLE game_events (
    id INTEGER PRIMARY KEY,
    participant_id TEXT NOT NULL REFERENCES participants(id) ON DELETE CASCADE,
    episode INTEGER,                     -- NULL for a connection event between episodes
    seq INTEGER NOT NULL,                -- order within one run of the link (restarts with each session)
    type TEXT NOT NULL,                  -- a message type (hello, episode_start, button_held, ...) or
                                         -- connected | disconnected | no_game | rejected | invalid | out_of_order
    t_monotonic REAL NOT NULL,
    t_wall REAL NOT NULL,
    payload TEXT NOT NULL                -- JSON: "from" (game | runner | link) and the message's fields
);

CREATE INDEX game_events_by_episode ON game_events (participant_id, episode, seq);
