"""Opening the study file (schema version, migrations, WAL) and its transactions: the
outermost writing one takes the write lock at once, a read snapshot sees one moment.

The connection is plain sqlite3; its sqlite-utils wrapper (`db`, for inserts, upserts and
migrations) is made the first time it is asked for, so a read command that only queries
(`participant list`) never imports sqlite-utils, nor the numpy sqlite-utils imports."""

from __future__ import annotations

import json
import os
import sqlite3
import time
from collections.abc import Iterator
from contextlib import contextmanager
from functools import cached_property
from pathlib import Path
from typing import TYPE_CHECKING, Any, Self

from colearn_cli.store.schema import (
    SCHEMA_VERSION,
    StoreError,
    StoreUnavailable,
    begin_immediate,
    check_not_newer,
    connect,
    default_db_path,
    migrations,
    pending,
)

if TYPE_CHECKING:
    import sqlite_utils


class StoreBase:
    """The connection and its transactions; the tables' reads and writes are the mixins of
    store.py's Store."""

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
        try:
            conn.execute("PRAGMA foreign_keys = ON")
            # what sqlite_utils.Database sets on a connection it wraps: set here, so that the
            # connection behaves the same whether or not `db` has been asked for yet
            conn.execute("PRAGMA recursive_triggers = ON")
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

    @cached_property
    def db(self) -> sqlite_utils.Database:
        """The connection wrapped by sqlite-utils (imported here, without pandas)."""
        from colearn_cli.store._sqlite_utils import import_sqlite_utils

        return import_sqlite_utils().Database(self.conn)  # type: ignore[no-any-return]

    def _rows(self, sql: str, params: tuple[Any, ...] = ()) -> list[dict[str, Any]]:
        """The rows as dicts of column to value, as sqlite-utils' `query` gives them, on the
        plain connection (a listing needs no sqlite-utils)."""
        cursor = self.conn.execute(sql, params)
        names = [d[0] for d in cursor.description]
        return [dict(zip(names, row)) for row in cursor.fetchall()]

    def close(self) -> None:
        self.conn.close()

    def __enter__(self) -> Self:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()

    @contextmanager
    def atomic(self) -> Iterator[Self]:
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
    def snapshot(self) -> Iterator[Self]:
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

    @property
    def where(self) -> str:
        return str(self.path) if self.path else ":memory:"

    def set_status(self, pid: str, status: str) -> None:
        self.conn.execute("UPDATE participants SET status = ? WHERE id = ?", (status, pid))

    def audit(self, pid: str | None, action: str, detail: dict[str, Any]) -> None:
        self.conn.execute(
            "INSERT INTO audit_log (at_wall, participant_id, action, detail_json) VALUES (?, ?, ?, ?)",
            (time.time(), pid, action, json.dumps(detail, sort_keys=True, default=str)),
        )
