"""Opening the study file: where it is, its schema version, read-only or writing, busy waits.

- **Schema version**: the number of the newest db/migrations/NNNN_*.sql this colearn knows
  (`SCHEMA_VERSION`), kept in the file's `PRAGMA user_version`. A file whose version is
  newer, or that records a migration this colearn does not know, was written by a newer
  colearn: it is refused with a line naming both versions, never opened or written.
- **Read-only opening** (`readonly=True`, the read commands): the file must exist, is never
  created or migrated, and takes no write (`PRAGMA query_only`). It is opened `mode=rw` so
  that, being the last connection, it removes the -wal and -shm files SQLite makes beside a
  WAL database (a `mode=ro` connection cannot, and leaves them behind); a file (or folder)
  the process may not write is opened `mode=ro`, `immutable=1` when no -wal is beside it
  (`_read_uri`). A writing command on such a file is refused first (`write_problem`).
- **Busy**: every connection waits `timeout_s` for a lock; a writing transaction takes the
  write lock at its start (`BEGIN IMMEDIATE`, see `begin_immediate`) and retries for
  `BUSY_WAIT_S` in all, so two writers queue rather than fail half-way; if it still cannot,
  one StoreError line says who holds the file.
"""

from __future__ import annotations

import os
import re
import sqlite3
import time
from pathlib import Path
from typing import TYPE_CHECKING, Final

from colearn_cli.errors import EnvironmentFailure

if TYPE_CHECKING:
    import sqlite_utils
    from sqlite_utils.migrations import Migrations

MIGRATIONS_DIR = Path(__file__).resolve().parents[2] / "db" / "migrations"
DEFAULT_DB = "colearn.db"
ENV_DB = "COLEARN_DB"
MIGRATION_SET: Final = "colearn"
#: how long a writing transaction waits for another writer in all (it retries in between)
BUSY_WAIT_S: Final = 30.0


class StoreError(RuntimeError):
    """The database cannot be used as asked (an unknown participant, ...): one clear line,
    exit code 2."""


class StoreUnavailable(StoreError, EnvironmentFailure):
    """The file cannot be used right now (its folder does not exist, it cannot be written,
    it is busy, damaged or from a newer colearn): one clear line, exit code 1."""


def default_db_path(explicit: str | os.PathLike[str] | None = None) -> Path:
    """--db PATH, else $COLEARN_DB, else colearn.db in the working directory. A path that is
    empty or names a folder is refused (StoreError) before anything touches it."""
    if explicit is not None:
        where, text = "--db", os.fspath(explicit)
    else:
        where, text = f"${ENV_DB}", os.environ.get(ENV_DB) or DEFAULT_DB
    if not str(text).strip() or str(text) == ".":
        raise StoreError(f"{where} {str(text)!r}: names no file; allowed: a path to a SQLite file")
    path = Path(text)
    if path.is_dir():
        raise StoreError(f"{where} {path}: is a folder; allowed: a path to a SQLite file")
    return path


def _split_sql(script: str) -> list[str]:
    statements, buf = [], ""
    for line in script.splitlines(keepends=True):
        buf += line
        if sqlite3.complete_statement(buf):
            if buf.strip():
                statements.append(buf.strip())
            buf = ""
    if buf.strip() and not all(
        l.strip().startswith("--") or not l.strip() for l in buf.splitlines()
    ):
        raise ValueError(f"incomplete SQL statement at the end of a migration: {buf[:60]!r}")
    return statements


def migration_files() -> list[Path]:
    return sorted(MIGRATIONS_DIR.glob("*.sql"))


def migrations() -> Migrations:
    """Every db/migrations/NNNN_*.sql file, in order, as one sqlite-utils migration set."""
    from colearn_cli.store._sqlite_utils import import_sqlite_utils

    import_sqlite_utils()
    from sqlite_utils.migrations import Migrations

    m = Migrations(MIGRATION_SET)
    for path in migration_files():
        sql = path.read_text(encoding="utf-8")

        def apply(db: sqlite_utils.Database, sql: str = sql) -> None:
            for stmt in _split_sql(sql):
                db.execute(stmt)

        m(name=path.stem)(apply)
    return m


def _number(name: str) -> int:
    found = re.match(r"(\d+)_", name)
    return int(found.group(1)) if found else 0


#: the schema this colearn writes: the number of its newest migration
SCHEMA_VERSION: Final = max((_number(p.stem) for p in migration_files()), default=0)


def schema_version(conn: sqlite3.Connection) -> int:
    """The file's schema version (its user_version, else its newest applied migration)."""
    version = int(conn.execute("PRAGMA user_version").fetchone()[0])
    return max(version, max((_number(n) for n in _applied(conn)), default=0))


def _applied(conn: sqlite3.Connection) -> list[str]:
    has = conn.execute(
        "SELECT 1 FROM sqlite_master WHERE type = 'table' AND name = '_sqlite_migrations'"
    ).fetchone()
    if not has:
        return []
    return [
        r[0]
        for r in conn.execute(
            "SELECT name FROM _sqlite_migrations WHERE migration_set = ?", (MIGRATION_SET,)
        )
    ]


def check_not_newer(conn: sqlite3.Connection, where: str) -> int:
    """The file's schema version; StoreError if a newer colearn wrote it."""
    version = schema_version(conn)
    known = {p.stem for p in migration_files()}
    unknown = sorted(set(_applied(conn)) - known)
    if version > SCHEMA_VERSION or unknown:
        extra = f" (migration {unknown[0]} is not one it knows)" if unknown else ""
        raise StoreUnavailable(
            f"{where} has schema version {version}, newer than this colearn's {SCHEMA_VERSION}"
            f"{extra}: it was written by a newer colearn; upgrade colearn to use it"
        )
    return version


def pending(conn: sqlite3.Connection) -> list[str]:
    applied = set(_applied(conn))
    return [p.stem for p in migration_files() if p.stem not in applied]


def write_problem(path: Path) -> str | None:
    """Why a writing command cannot write the file at `path` (None: it can). SQLite keeps
    its -wal and -shm files beside the database, so the folder must be writable too."""
    folder = path.parent if str(path.parent) else Path(".")
    if not folder.exists():
        return f"{path}: the folder {folder} does not exist"
    if not path.exists():
        if not os.access(folder, os.W_OK | os.X_OK):
            return f"{path}: cannot create the database: the folder {folder} is not writable"
        return None
    if not os.access(path, os.W_OK):
        return f"{path}: the database file is read-only; this command writes to it"
    if not os.access(folder, os.W_OK | os.X_OK):
        return (
            f"{path}: the folder {folder} is read-only, and SQLite writes its -wal and -shm"
            " files beside the database; this command writes to it"
        )
    return None


def _read_uri(path: Path) -> str:
    """The URI a read command opens `path` with. Where this process may write the file and
    its folder: `mode=rw` (query_only keeps it from writing), so that, as the last connection,
    it removes the -wal and -shm SQLite makes. Elsewhere `mode=ro`; with no -wal beside the
    file (every writer has closed it) also `immutable=1`, since SQLite cannot make the -shm a
    WAL file needs in a folder it may not write, and there is nothing the file lacks."""
    base = path.resolve().as_uri()
    if write_problem(path) is None:
        return f"{base}?mode=rw"
    wal = path.with_name(path.name + "-wal")
    if not wal.exists() or wal.stat().st_size == 0:
        return f"{base}?mode=ro&immutable=1"
    folder = path.parent if str(path.parent) else Path(".")
    shm = path.with_name(path.name + "-shm")
    if not shm.exists() and not os.access(folder, os.W_OK | os.X_OK):
        raise StoreUnavailable(
            f"{path}: {wal.name} holds changes not yet in the file, and without {shm.name}"
            f" (which SQLite cannot make in {folder}) this user cannot read them; open it once"
            " as a user who may write the folder, or copy the files to a folder of your own"
        )
    return f"{base}?mode=ro"


def connect(path: Path, *, readonly: bool, timeout_s: float) -> sqlite3.Connection:
    """A connection to an existing file (readonly) or one that may create it."""
    where = str(path)
    if readonly and not path.exists():
        raise StoreError(f"{where}: no such database file")
    if readonly:
        if not path.parent.exists():
            raise StoreUnavailable(f"{where}: the folder {path.parent} does not exist")
        target, uri = _read_uri(path), True
    else:
        problem = write_problem(path)
        if problem:
            raise StoreUnavailable(problem)
        target, uri = str(path), False
    try:
        conn = sqlite3.connect(
            target, uri=uri, timeout=timeout_s, isolation_level=None, check_same_thread=False
        )
    except sqlite3.Error as exc:
        raise StoreUnavailable(f"{where}: cannot open the database ({exc})") from None
    if readonly:
        conn.execute("PRAGMA query_only = ON")
    return conn


def begin_immediate(conn: sqlite3.Connection, where: str) -> None:
    """BEGIN IMMEDIATE: the write lock now (each try waits the connection's busy timeout),
    retried for BUSY_WAIT_S in all; then one clear line."""
    deadline = time.monotonic() + BUSY_WAIT_S
    while True:
        try:
            conn.execute("BEGIN IMMEDIATE")
            return
        except sqlite3.OperationalError as exc:
            if "locked" not in str(exc) and "busy" not in str(exc):
                raise
            if time.monotonic() >= deadline:
                raise StoreUnavailable(
                    f"{where} is busy: another colearn has been writing it for {BUSY_WAIT_S:g} s;"
                    " try again when it has finished"
                ) from None
            time.sleep(0.05)
