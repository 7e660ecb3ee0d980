-- colearn issue 12: how a live session ran, so that `colearn run --resume` continues the run
-- that stopped exactly as it ran (world, human, speed, hardware, game flags, seed), as JSON:
-- {"world": "events", "human": "puller", "speed": 2.0, "hardware": null, "game": false,
--  "game_view": false, "gui": false, "seed": 123}  (speed null: as fast as the world runs).
-- NULL for sessions from before this migration (their world and human columns still say).

ALTER TABLE sessions ADD COLUMN settings_json TEXT;
