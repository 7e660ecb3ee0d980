"""The game's event log in the study file (the game_events table of db/migrations/0004)."""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

from colearn_cli.store.store import Store

#: the event dict's keys (game/link.py EVENT_COLUMNS) and the table's columns they fill
COLUMNS = {
    "participant": "participant_id",
    "episode": "episode",
    "seq": "seq",
    "type": "type",
    "t_monotonic": "t_monotonic",
    "t_wall": "t_wall",
    "payload": "payload",
}


def write_game_events(
    store: Store, events: Sequence[dict[str, Any]], participant: str | None = None
) -> int:
    """Insert logged game events (one dict each, as GameLink logs them); returns how many.

    Call it inside the episode's `store.atomic()` to keep an episode and its game events
    together. `participant` fills events the link logged without one."""
    rows = []
    for event in events:
        row = {column: event.get(key) for key, column in COLUMNS.items()}
        if not row["participant_id"]:
            row["participant_id"] = participant
        rows.append(row)
    if rows:
        store.db.table("game_events").insert_all(rows)
    return len(rows)


def game_events(store: Store, participant: str, episode: int | None = None) -> list[dict[str, Any]]:
    """The stored events of a participant (of one episode if given), in logged order."""
    sql = "SELECT * FROM game_events WHERE participant_id = ?"
    args: list[Any] = [participant]
    if episode is not None:
        sql += " AND episode = ?"
        args.append(episode)
    return list(store.db.query(sql + " ORDER BY id", args))
