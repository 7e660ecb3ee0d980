"""A run's writes and reads: sessions, sets, episodes with their steps and Q-tables,
checkpoints, and the experimenter's marks (notes, liability overrides, pauses)."""

from __future__ import annotations

import json
import time
from collections.abc import Sequence
from typing import Any

from colearn_cli.store.base import StoreBase
from colearn_cli.store.rows import (
    _INSERT_EPISODE,
    _INSERT_Q,
    _INSERT_STEP,
    EpisodeRow,
    _episode_values,
    _step_values,
    q_json,
)
from colearn_cli.store.schema import StoreError


class RunRecords(StoreBase):
    """Sessions, sets, episodes and checkpoints: what a run writes and reads back to resume."""

    def begin_session(
        self,
        pid: str,
        *,
        world: str,
        human: str | None,
        command: str | None,
        wall: float,
        mono: float,
        resumed: bool,
        version: str,
        settings: dict[str, Any] | None = None,
    ) -> int:
        """A new session row; `settings`: how a live run runs (live/settings.py), for --resume."""
        with self.atomic():
            cur = self.conn.execute(
                "INSERT INTO sessions (participant_id, started_wall, started_mono, world, human, command,"
                " colearn_version, resumed, settings_json) VALUES (?, ?, ?, ?, ?, ?, ?, ?, ?)",
                (
                    pid,
                    wall,
                    mono,
                    world,
                    human,
                    command,
                    version,
                    int(resumed),
                    None if settings is None else json.dumps(settings, sort_keys=True),
                ),
            )
            self.set_status(pid, "running")
            self.audit(pid, "session_started", {"world": world, "human": human, "resumed": resumed})
        assert cur.lastrowid is not None
        return cur.lastrowid

    def end_session(self, session_id: int, wall: float) -> None:
        self.conn.execute("UPDATE sessions SET ended_wall = ? WHERE id = ?", (wall, session_id))

    def upsert_set(
        self,
        pid: str,
        set_index: int,
        *,
        session_id: int | None,
        status: str,
        set_seconds: float,
        elapsed_s: float,
        episodes: int,
        started_wall: float | None = None,
        ended_wall: float | None = None,
    ) -> None:
        self.conn.execute(
            "INSERT INTO sets (participant_id, set_index, session_id, status, set_seconds, elapsed_s,"
            " episodes, started_wall, ended_wall) VALUES (?, ?, ?, ?, ?, ?, ?, ?, ?)"
            " ON CONFLICT(participant_id, set_index) DO UPDATE SET session_id = excluded.session_id,"
            " status = excluded.status, elapsed_s = excluded.elapsed_s, episodes = excluded.episodes,"
            " started_wall = COALESCE(sets.started_wall, excluded.started_wall),"
            " ended_wall = COALESCE(excluded.ended_wall, sets.ended_wall)",
            (
                pid,
                set_index,
                session_id,
                status,
                set_seconds,
                elapsed_s,
                episodes,
                started_wall,
                ended_wall,
            ),
        )

    def sets(self, pid: str) -> list[dict[str, Any]]:
        return list(
            self.db.query("SELECT * FROM sets WHERE participant_id = ? ORDER BY set_index", [pid])
        )

    # -- episodes -----------------------------------------------------------------------
    def write_episodes(self, rows: Sequence[EpisodeRow]) -> None:
        """Insert finished episodes with their steps and Q-tables (inside a transaction)."""
        conn = self.conn
        conn.executemany(_INSERT_EPISODE, [_episode_values(r) for r in rows])
        conn.executemany(_INSERT_STEP, [v for r in rows for v in _step_values(r)])
        conn.executemany(
            _INSERT_Q,
            [
                (r.participant_id, r.episode, q_json(r.q_after))
                for r in rows
                if r.result.outcome != "aborted"
            ],
        )

    def save_checkpoint(
        self,
        pid: str,
        *,
        episode: int,
        set_index: int,
        set_elapsed_s: float,
        agent_state: dict[str, Any],
        world_state: dict[str, Any],
    ) -> None:
        self.conn.execute(
            "INSERT INTO checkpoints (participant_id, episode, set_index, set_elapsed_s, agent_json,"
            " world_json, updated_wall) VALUES (?, ?, ?, ?, ?, ?, ?) ON CONFLICT(participant_id) DO UPDATE"
            " SET episode = excluded.episode, set_index = excluded.set_index,"
            " set_elapsed_s = excluded.set_elapsed_s, agent_json = excluded.agent_json,"
            " world_json = excluded.world_json, updated_wall = excluded.updated_wall",
            (
                pid,
                episode,
                set_index,
                set_elapsed_s,
                json.dumps(agent_state),
                json.dumps(world_state),
                time.time(),
            ),
        )

    def checkpoint(self, pid: str) -> dict[str, Any] | None:
        rows = list(self.db.query("SELECT * FROM checkpoints WHERE participant_id = ?", [pid]))
        if not rows:
            return None
        row = rows[0]
        row["agent"] = json.loads(row.pop("agent_json"))
        row["world"] = json.loads(row.pop("world_json"))
        return row

    def last_episode(self, pid: str) -> int:
        row = self.conn.execute(
            "SELECT MAX(episode) FROM episodes WHERE participant_id = ?", (pid,)
        ).fetchone()
        return int(row[0] or 0)

    def episodes(self, pid: str | None = None) -> list[dict[str, Any]]:
        if pid is None:
            return list(self.db.query("SELECT * FROM episodes ORDER BY participant_id, episode"))
        return list(
            self.db.query("SELECT * FROM episodes WHERE participant_id = ? ORDER BY episode", [pid])
        )

    def episodes_with_overrides(self, pid: str | None = None) -> list[dict[str, Any]]:
        """Episodes with the experimenter's liability override (NULL where none) as a column."""
        sql = (
            "SELECT e.*, o.override AS liability_override FROM episodes e LEFT JOIN liability_overrides o"
            " ON o.participant_id = e.participant_id AND o.episode = e.episode"
        )
        if pid is None:
            return list(self.db.query(sql + " ORDER BY e.participant_id, e.episode"))
        return list(self.db.query(sql + " WHERE e.participant_id = ? ORDER BY e.episode", [pid]))

    def qtables(self, pid: str) -> list[tuple[int, list[float]]]:
        return [
            (int(ep), json.loads(q))
            for ep, q in self.conn.execute(
                "SELECT episode, q_json FROM qtables WHERE participant_id = ? ORDER BY episode",
                (pid,),
            )
        ]


class ExperimenterMarks(StoreBase):
    """What the experimenter adds during a run: notes, liability overrides, pauses."""

    def add_note(
        self,
        pid: str,
        text: str,
        *,
        set_index: int | None,
        episode: int | None,
        wall: float,
        mono: float,
    ) -> None:
        with self.atomic():
            self.conn.execute(
                "INSERT INTO notes (participant_id, set_index, episode, at_wall, at_mono, text) VALUES (?, ?, ?, ?, ?, ?)",
                (pid, set_index, episode, wall, mono, text),
            )

    def override_liability(
        self, pid: str, episode: int, override: str, reason: str | None = None
    ) -> None:
        if override not in ("robot", "human"):
            raise StoreError(
                f"liability override {override!r} is not allowed; allowed: robot, human"
            )
        rows = list(
            self.db.query(
                "SELECT outcome, liability FROM episodes WHERE participant_id = ? AND episode = ?",
                [pid, episode],
            )
        )
        if not rows:
            raise StoreError(f"participant {pid} has no episode {episode}")
        if rows[0]["outcome"] != "failure":
            raise StoreError(
                f"episode {episode} of {pid} is a {rows[0]['outcome']}; only failures have a liability"
            )
        with self.atomic():
            self.conn.execute(
                "INSERT INTO liability_overrides (participant_id, episode, automatic, override, reason, at_wall)"
                " VALUES (?, ?, ?, ?, ?, ?) ON CONFLICT(participant_id, episode) DO UPDATE SET"
                " override = excluded.override, reason = excluded.reason, at_wall = excluded.at_wall",
                (pid, episode, rows[0]["liability"], override, reason, time.time()),
            )
            self.audit(
                pid,
                "liability_override",
                {
                    "episode": episode,
                    "automatic": rows[0]["liability"],
                    "override": override,
                    "reason": reason,
                },
            )

    def begin_pause(self, pid: str, set_index: int, reason: str, wall: float, mono: float) -> int:
        cur = self.conn.execute(
            "INSERT INTO pauses (participant_id, set_index, reason, started_wall, started_mono) VALUES (?, ?, ?, ?, ?)",
            (pid, set_index, reason, wall, mono),
        )
        assert cur.lastrowid is not None
        return cur.lastrowid

    def end_pause(self, pause_id: int, wall: float, mono: float) -> None:
        self.conn.execute(
            "UPDATE pauses SET ended_wall = ?, ended_mono = ? WHERE id = ?", (wall, mono, pause_id)
        )
