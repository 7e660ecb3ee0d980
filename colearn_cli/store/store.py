"""The one SQLite file: schema from db/migrations, one transaction per episode (or per set)."""

from __future__ import annotations

import json
import math
import os
import sqlite3
import time
from collections.abc import Iterator, Sequence
from contextlib import contextmanager
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import sqlite_utils

from colearn_cli.core.episode import EpisodeResult
from colearn_cli.store.schema import DEFAULT_DB as DEFAULT_DB
from colearn_cli.store.schema import ENV_DB as ENV_DB
from colearn_cli.store.schema import MIGRATIONS_DIR as MIGRATIONS_DIR
from colearn_cli.store.schema import (
    SCHEMA_VERSION,
    begin_immediate,
    check_not_newer,
    connect,
    migrations,
    pending,
)
from colearn_cli.store.schema import StoreError as StoreError
from colearn_cli.store.schema import StoreUnavailable as StoreUnavailable
from colearn_cli.store.schema import _split_sql as _split_sql
from colearn_cli.store.schema import default_db_path as default_db_path


@dataclass(frozen=True)
class EpisodeRow:
    """One finished episode as the store writes it."""

    participant_id: str
    episode: int
    set_index: int
    session_id: int | None
    result: EpisodeResult
    q_after: Sequence[float]
    set_clock_start_s: float
    wall_start: float
    wall_end: float
    mono_start: float
    mono_end: float


_EPISODE_COLS = (
    "participant_id",
    "episode",
    "set_index",
    "session_id",
    "outcome",
    "end_cause",
    "score",
    "robot_reward",
    "seconds_left",
    "duration_s",
    "strategy",
    "liability",
    "epsilon_before",
    "epsilon_after",
    "n_steps",
    "explored_steps",
    "human_strategy",
    "p_palm_up",
    "p_palm_down",
    "set_clock_start_s",
    "t_reset",
    "t_start",
    "t_end",
    "wall_start",
    "wall_end",
    "mono_start",
    "mono_end",
)
_STEP_COLS = (
    "participant_id",
    "episode",
    "step",
    "phase",
    "state",
    "action",
    "reward",
    "next_phase",
    "next_state",
    "done",
    "explored",
    "epsilon",
    "delta",
    "t_start",
    "t_end",
    "hand_in_ws",
    "palm_up",
    "displaced",
    "partly_open",
    "initial",
)
_INSERT_EPISODE = f"INSERT INTO episodes ({', '.join(_EPISODE_COLS)}) VALUES ({', '.join('?' * len(_EPISODE_COLS))})"
_INSERT_STEP = (
    f"INSERT INTO steps ({', '.join(_STEP_COLS)}) VALUES ({', '.join('?' * len(_STEP_COLS))})"
)
_INSERT_Q = "INSERT INTO qtables (participant_id, episode, q_json) VALUES (?, ?, ?)"


#: round(x, 12) and its JSON text per Q-value seen: an episode changes a handful of a table's
#: entries, so the rest are the texts of the episode before (cleared when it grows large)
_Q_TEXT: dict[float, str] = {}


def q_json(q: Sequence[float]) -> str:
    """json.dumps([round(float(x), 12) for x in q]), byte for byte, in a fraction of the time."""
    texts = _Q_TEXT
    out = []
    for x in q:
        if x == 0.0:  # not a key: -0.0 == 0.0, and json writes them apart
            out.append("-0.0" if math.copysign(1.0, x) < 0 else "0.0")
            continue
        t = texts.get(x)
        if t is None:
            x = float(x)
            if x != x or x in (math.inf, -math.inf):  # json's NaN and Infinity
                return json.dumps([round(float(v), 12) for v in q])
            if len(texts) > 100_000:
                texts.clear()
            t = texts[x] = repr(round(x, 12))
        out.append(t)
    return "[" + ", ".join(out) + "]"


def _episode_values(row: EpisodeRow) -> tuple[Any, ...]:
    r = row.result
    return (
        row.participant_id,
        row.episode,
        row.set_index,
        row.session_id,
        r.outcome,
        r.end_cause,
        r.score,
        r.robot_reward,
        r.seconds_left,
        r.duration_s,
        r.strategy,
        r.liability,
        r.epsilon_before,
        r.epsilon_after,
        len(r.steps),
        sum(1 for s in r.steps if s.explored),
        r.human_strategy,
        r.preference.get("palm_up"),
        r.preference.get("palm_down"),
        row.set_clock_start_s,
        r.t_reset,
        r.t_start,
        r.t_end,
        row.wall_start,
        row.wall_end,
        row.mono_start,
        row.mono_end,
    )


def _step_values(row: EpisodeRow) -> list[tuple[Any, ...]]:
    pid, ep = row.participant_id, row.episode
    out = []
    for s in row.result.steps:
        o = s.observation
        out.append(
            (
                pid,
                ep,
                s.index,
                s.phase,
                s.state,
                s.action,
                s.reward,
                s.next_phase,
                s.next_state,
                int(s.done),
                int(s.explored),
                s.epsilon,
                s.delta,
                s.t_start,
                s.t_end,
                int(o.hand_in_ws),
                int(o.palm_up),
                int(o.displaced),
                int(o.partly_open),
                int(o.initial),
            )
        )
    return out


class Store:
    """Nothing else writes the file. Live studies commit every episode; simulated ones may
    batch a set into one transaction (its seed re-creates it)."""

    def __init__(
        self,
        path: str | os.PathLike[str] | None = None,
        *,
        memory: bool = False,
        durable: bool = True,
        timeout_s: float = 5.0,
        readonly: bool = False,
    ) -> None:
        self.readonly = readonly
        if memory:
            self.path: Path | None = None
            conn = sqlite3.connect(":memory:", isolation_level=None, check_same_thread=False)
        else:
            self.path = default_db_path(path)
            conn = connect(self.path, readonly=readonly, timeout_s=timeout_s)
        self.conn = conn
        self.db = sqlite_utils.Database(conn)
        try:
            conn.execute("PRAGMA foreign_keys = ON")
            self.schema_version = check_not_newer(conn, self.where)
            if readonly:
                todo = pending(conn)
                if todo:
                    raise StoreUnavailable(
                        f"{self.where} has schema version {self.schema_version}, older than this"
                        f" colearn's {SCHEMA_VERSION}; a read command does not upgrade it:"
                        f" `colearn doctor --db {self.where} --upgrade` does"
                    )
                return
            if not memory:
                conn.execute("PRAGMA journal_mode = WAL")
                conn.execute(f"PRAGMA synchronous = {'FULL' if durable else 'NORMAL'}")
            if pending(conn):
                migrations().apply(self.db)
            if self.schema_version != SCHEMA_VERSION:
                conn.execute(f"PRAGMA user_version = {SCHEMA_VERSION}")
                self.schema_version = SCHEMA_VERSION
        except StoreError:
            conn.close()
            raise
        except sqlite3.DatabaseError as exc:
            conn.close()
            raise StoreUnavailable(
                f"{self.where}: not a colearn database or damaged ({exc})"
            ) from None

    def close(self) -> None:
        self.conn.close()

    def __enter__(self) -> Store:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()

    @contextmanager
    def atomic(self) -> Iterator[Store]:
        """One transaction: everything inside is written whole or not at all. The outermost
        takes the write lock at once (BEGIN IMMEDIATE, waiting for another writer); inner
        ones are savepoints."""
        if self.conn.in_transaction:
            with self.db.atomic():
                yield self
            return
        begin_immediate(self.conn, self.where)
        try:
            yield self
        except BaseException:
            if self.conn.in_transaction:
                self.conn.execute("ROLLBACK")
            raise
        self.conn.execute("COMMIT")

    @contextmanager
    def snapshot(self) -> Iterator[Store]:
        """One read transaction: every read inside sees the file as it was when it began,
        whatever other connections commit meanwhile (an export's files agree with each other).
        Inside a transaction already, that one is the snapshot."""
        conn = self.conn
        if conn.in_transaction:
            yield self
            return
        conn.execute("BEGIN")
        try:
            # a deferred BEGIN takes its snapshot at the first read: take it now
            conn.execute("SELECT COUNT(*) FROM sqlite_master").fetchone()
            yield self
        finally:
            if conn.in_transaction:
                conn.execute("ROLLBACK")

    # -- participants ---------------------------------------------------------------------
    def add_participant(
        self,
        pid: str,
        *,
        protocol_name: str,
        protocol_values: dict[str, Any],
        layout: str,
        kind: str = "live",
        condition: str | None = None,
        note: str | None = None,
        human: str | None = None,
        world: str | None = None,
        seed: int | None = None,
        variant: dict[str, Any] | None = None,
    ) -> None:
        if self.participant(pid) is not None:
            raise StoreError(f"participant {pid} already exists in {self.where}")
        with self.atomic():
            self.db.table("participants").insert(
                {
                    "id": pid,
                    "kind": kind,
                    "condition": condition,
                    "note": note,
                    "human": human,
                    "world": world,
                    "protocol_name": protocol_name,
                    "protocol_json": json.dumps(protocol_values, sort_keys=True),
                    "variant_json": json.dumps(variant, sort_keys=True) if variant else None,
                    "seed": seed,
                    "layout": layout,
                    "status": "enrolled",
                    "created_wall": time.time(),
                }
            )
            self.audit(pid, "participant_added", {"kind": kind, "condition": condition})

    @property
    def where(self) -> str:
        return str(self.path) if self.path else ":memory:"

    def participant(self, pid: str) -> dict[str, Any] | None:
        rows = list(self.db.query("SELECT * FROM participants WHERE id = ?", [pid]))
        return rows[0] if rows else None

    def participants(self) -> list[dict[str, Any]]:
        return list(self.db.query("SELECT * FROM participants ORDER BY created_wall, id"))

    def set_status(self, pid: str, status: str) -> None:
        self.conn.execute("UPDATE participants SET status = ? WHERE id = ?", (status, pid))

    def withdraw(self, pid: str, reason: str | None = None) -> dict[str, int]:
        """Delete every row of a participant and leave nothing of the ID in the file: the rows
        are counted before anything is deleted (the cascade would hide them), the audit keeps
        a withdrawal number instead of the ID, deleted content is overwritten with zeros
        (secure_delete) and the write-ahead log is emptied into the file."""
        if self.participant(pid) is None:
            raise StoreError(f"unknown participant {pid} in {self.where}")
        counts: dict[str, int] = {}
        self.conn.execute("PRAGMA secure_delete = ON")
        try:
            with self.atomic():
                tables = self.participant_tables()
                for table in tables:
                    col = "id" if table == "participants" else "participant_id"
                    row = self.conn.execute(
                        f"SELECT COUNT(*) FROM [{table}] WHERE [{col}] = ?", (pid,)
                    ).fetchone()
                    counts[table] = int(row[0])
                for table in tables:
                    col = "id" if table == "participants" else "participant_id"
                    self.conn.execute(f"DELETE FROM [{table}] WHERE [{col}] = ?", (pid,))
                self.conn.execute("DELETE FROM audit_log WHERE participant_id = ?", (pid,))
                number = 1 + int(
                    self.conn.execute(
                        "SELECT COUNT(*) FROM audit_log WHERE action = 'participant_withdrawn'"
                    ).fetchone()[0]
                )
                self.audit(
                    None,
                    "participant_withdrawn",
                    {"withdrawal": number, "deleted_rows": counts, "reason": reason},
                )
        finally:
            self.conn.execute("PRAGMA secure_delete = OFF")
        if self.path is not None and not self.conn.in_transaction:
            # the log's frames still hold the deleted pages: copy them into the file, empty it
            # (inside a caller's transaction, e.g. a simulation replacing its own, that waits)
            self.conn.execute("PRAGMA wal_checkpoint(TRUNCATE)")
        return counts

    def participant_tables(self) -> list[str]:
        """Every table holding rows of a participant (children first), audit log excluded."""
        # asked for every run of a sweep: remembered while the schema stays as it is
        version = self.conn.execute("PRAGMA schema_version").fetchone()[0]
        cached = getattr(self, "_participant_tables", None)
        if cached is not None and cached[0] == version:
            return list(cached[1])
        names = []
        for t in self.db.table_names():
            if t in ("audit_log", "participants") or t.startswith("_"):
                continue
            if "participant_id" in self.db[t].columns_dict:
                names.append(t)
        order = {"steps": 0, "qtables": 0, "liability_overrides": 1, "episodes": 2}
        names.sort(key=lambda n: order.get(n, 1))
        self._participant_tables = (version, [*names, "participants"])
        return names + ["participants"]

    # -- sessions and sets --------------------------------------------------------------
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

    # -- the experimenter's marks -------------------------------------------------------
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

    def audit(self, pid: str | None, action: str, detail: dict[str, Any]) -> None:
        self.conn.execute(
            "INSERT INTO audit_log (at_wall, participant_id, action, detail_json) VALUES (?, ?, ?, ?)",
            (time.time(), pid, action, json.dumps(detail, sort_keys=True, default=str)),
        )
