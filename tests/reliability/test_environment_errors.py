"""Exit codes say whose the fault is (errors.py's table): 2 when the command is wrong, 1 when
the machine stops a well-formed command (a missing folder, a file or folder that cannot be
written, a busy or damaged database). A database its user may not write is still read by the
read commands, and refused in one line, with nothing written, by those that write."""

from __future__ import annotations

import hashlib
import json
import os
import shutil
import sqlite3
import subprocess
import sys
import tempfile
from collections.abc import Iterator
from pathlib import Path

import pytest
from typer.testing import CliRunner

from colearn_cli.cli.main import app
from colearn_cli.errors import EXIT_ENVIRONMENT, EXIT_USAGE, UsageError, exit_code
from colearn_cli.store import Store, StoreError, StoreUnavailable

runner = CliRunner()
PID = "P-RDNL"


def _one_line(res: object, code: int) -> str:
    assert res.exit_code == code, (res.exit_code, res.output)  # type: ignore[attr-defined]
    line = res.stderr.strip()  # type: ignore[attr-defined]
    assert line.startswith("colearn: error: ") and "\n" not in line, line
    return line


def test_exit_code_is_decided_in_one_place() -> None:
    assert exit_code(UsageError("x")) == EXIT_USAGE == 2
    assert exit_code(StoreError("unknown participant")) == EXIT_USAGE
    assert exit_code(StoreUnavailable("busy")) == EXIT_ENVIRONMENT == 1
    assert exit_code(PermissionError(13, "Permission denied")) == EXIT_ENVIRONMENT
    assert exit_code(sqlite3.OperationalError("disk I/O error")) == EXIT_ENVIRONMENT


def test_a_folder_that_does_not_exist_is_the_environment(tmp_path: Path) -> None:
    db = tmp_path / "no" / "such" / "s.db"
    line = _one_line(runner.invoke(app, ["participant", "add", "--db", str(db)]), 1)
    assert "the folder" in line and "does not exist" in line
    assert not (tmp_path / "no").exists()
    # a usage error next to it stays 2: the command is wrong, whatever the machine
    Store(tmp_path / "s.db").close()
    res = runner.invoke(app, ["participant", "show", "P-NONE", "--db", str(tmp_path / "s.db")])
    assert res.exit_code == 2


def test_a_busy_database_is_the_environment(tmp_path: Path, monkeypatch) -> None:
    import colearn_cli.store.schema as schema

    db = tmp_path / "s.db"
    Store(db).close()
    monkeypatch.setattr(schema, "BUSY_WAIT_S", 0.2)
    monkeypatch.setitem(Store.__init__.__kwdefaults__, "timeout_s", 0.05)
    holder = sqlite3.connect(db, isolation_level=None)
    holder.execute("BEGIN IMMEDIATE")  # another writer holds the write lock
    try:
        res = runner.invoke(app, ["participant", "add", "P-BUSY", "--db", str(db)])
    finally:
        holder.execute("ROLLBACK")
        holder.close()
    assert "is busy" in _one_line(res, 1)
    with Store(db, readonly=True) as store:
        assert store.participants() == []


def test_a_damaged_database_is_the_environment(tmp_path: Path) -> None:
    db = tmp_path / "s.db"
    db.write_bytes(b"SQLite format 3\x00" + b"\x07" * 2000)
    assert "damaged" in _one_line(runner.invoke(app, ["participant", "add", "--db", str(db)]), 1)


def test_a_database_from_a_newer_colearn_is_the_environment(tmp_path: Path) -> None:
    db = tmp_path / "s.db"
    Store(db).close()
    with sqlite3.connect(db) as conn:
        conn.execute("PRAGMA user_version = 999")
    conn.close()
    for args in (["participant", "list"], ["participant", "add", "P-NEWR"]):
        line = _one_line(runner.invoke(app, [*args, "--db", str(db)]), 1)
        assert "schema version 999, newer than" in line, line


def _unprivileged() -> list[str] | None:
    """The prefix that runs a command as a user who may not write root's files (chmod does not
    stop root), [] when this process is not root, None when there is no way to drop root."""
    if os.geteuid() != 0:
        return []
    try:
        import pwd

        pwd.getpwnam("nobody")
    except KeyError:
        return None
    setpriv = shutil.which("setpriv")
    if setpriv:
        return [setpriv, "--reuid=nobody", "--regid=nogroup", "--clear-groups"]
    runuser = shutil.which("runuser")
    return [runuser, "-u", "nobody", "--"] if runuser else None


#: runs as the unprivileged user: every command in-process (one interpreter start), each
#: command's exit code and stderr as JSON
_CHILD = """
import json, sys
from typer.testing import CliRunner
from colearn_cli.cli.main import app
out = []
for args in json.loads(sys.argv[1]):
    res = CliRunner().invoke(app, args)
    out.append({"args": args, "code": res.exit_code, "stderr": res.stderr, "stdout": res.stdout})
print(json.dumps(out))
"""


@pytest.fixture
def shared_folder() -> Iterator[Path]:
    """A folder the unprivileged user can reach (pytest's own tmp_path is root's alone)."""
    folder = Path(tempfile.mkdtemp(prefix="colearn-ro-"))
    folder.chmod(0o755)
    yield folder
    for p in folder.rglob("*"):
        p.chmod(0o755 if p.is_dir() else 0o644)
    shutil.rmtree(folder)


def _snapshot(folder: Path) -> dict[str, str]:
    return {
        str(p.relative_to(folder)): hashlib.sha256(p.read_bytes()).hexdigest()
        for p in sorted(folder.rglob("*"))
        if p.is_file()
    }


def _as_unprivileged(prefix: list[str], todo: list[list[str]], home: Path) -> list[dict]:
    proc = subprocess.run(
        [*prefix, sys.executable, "-c", _CHILD, json.dumps(todo)],
        capture_output=True,
        text=True,
        timeout=300,
        env={**os.environ, "HOME": str(home), "MPLCONFIGDIR": str(home)},
    )
    assert proc.returncode == 0, proc.stderr
    return json.loads(proc.stdout)


def test_a_database_its_user_may_not_write_is_read_and_never_written(shared_folder: Path) -> None:
    prefix = _unprivileged()
    if prefix is None:
        pytest.skip("running as root with no `nobody` user or setpriv/runuser to drop to it")
    seed = shared_folder / "seed.db"
    res = runner.invoke(app, ["participant", "add", PID, "--protocol", "quick", "--db", str(seed)])
    assert res.exit_code == 0, res.output
    ro_file, ro_folder, out = (shared_folder / n for n in ("ro_file", "ro_folder", "out"))
    for folder in (ro_file, ro_folder, out):
        folder.mkdir()
        shutil.copy(seed, folder / "s.db")
    seed.unlink()
    (ro_file / "s.db").chmod(0o444)  # the file read-only, its folder not the user's
    if prefix:  # the file the user's own, its folder not writable by them
        os.chown(ro_folder / "s.db", 65534, 65534)
        os.chown(out, 65534, 65534)
    else:
        out.chmod(0o755)
    ro_folder.chmod(0o555)
    reads = [
        ["participant", "list", "--all"],
        ["participant", "show", PID],
        ["export", "--out", "{out}"],
        ["doctor", "--db-only"],
    ]
    writes = [
        ["participant", "add", "P-NEWW"],
        ["participant", "withdraw", PID, "--yes"],
        ["run", "-p", PID, "--human", "puller", "--headless", "--speed", "0"],
        ["simulate", "-n", "1", "--protocol", "quick", "-q"],
    ]
    todo = []
    for folder in (ro_file, ro_folder):
        db = str(folder / "s.db")
        for args in reads + writes:
            if args[0] == "doctor":
                args = ["doctor", "--db", db]
            else:
                args = [a.replace("{out}", str(out / folder.name)) for a in args] + ["--db", db]
            todo.append(args)
    before = _snapshot(ro_file) | {f"d/{k}": v for k, v in _snapshot(ro_folder).items()}
    results = _as_unprivileged(prefix, todo, home=out)
    after = _snapshot(ro_file) | {f"d/{k}": v for k, v in _snapshot(ro_folder).items()}
    assert after == before  # not a byte written, no -wal, -shm or lock file left behind
    n = len(reads)
    for i, r in enumerate(results):
        where = "ro_file" if i < len(results) // 2 else "ro_folder"
        if i % (n + len(writes)) < n:  # a read: works
            assert r["code"] == 0, (where, r)
        else:  # a write: one line, the environment's exit code, saying what to check
            line = r["stderr"].strip()
            assert r["code"] == 1 and line.startswith("colearn: error: "), (where, r)
            assert "\n" not in line and "this command writes to it" in line, (where, r)
            assert ("read-only" in line) and (where != "ro_folder" or "folder" in line), line
    assert PID in results[1]["stdout"] and PID in results[n + len(writes) + 1]["stdout"]
    for folder in (ro_file, ro_folder):
        episodes = (out / folder.name / "participants.csv").read_text()
        assert PID in episodes


def test_changes_left_in_a_wal_are_read_or_refused_in_one_line(shared_folder: Path) -> None:
    """A writer that has not closed the file leaves changes in its -wal: with the -shm beside
    it they are read; without it, in a folder the reader may not write, SQLite cannot read
    them, and the line says so (not "damaged")."""
    prefix = _unprivileged()
    if prefix is None:
        pytest.skip("running as root with no `nobody` user or setpriv/runuser to drop to it")
    from colearn_cli.core.protocol import load_protocol
    from colearn_cli.live.participants import enrol

    with_shm, without = shared_folder / "with_shm", shared_folder / "without"
    writer = Store(shared_folder / "s.db")
    writer.conn.execute("PRAGMA wal_autocheckpoint = 0")  # the enrolment stays in the -wal
    enrol(writer, load_protocol("quick"), PID)
    for folder, names in ((with_shm, ("", "-wal", "-shm")), (without, ("", "-wal"))):
        folder.mkdir()
        for n in names:
            shutil.copy(shared_folder / f"s.db{n}", folder / f"s.db{n}")
        folder.chmod(0o555)
    writer.close()
    todo = [["participant", "show", PID, "--db", str(f / "s.db")] for f in (with_shm, without)]
    read, refused = _as_unprivileged(prefix, todo, home=shared_folder)
    assert read["code"] == 0 and PID in read["stdout"], read
    line = refused["stderr"].strip()
    assert refused["code"] == 1 and line.startswith("colearn: error: ") and "\n" not in line
    assert "s.db-wal holds changes not yet in the file" in line, line


def test_a_lab_that_does_not_answer_is_the_environment_for_run_as_for_doctor(
    tmp_path: Path,
) -> None:
    import socket

    from colearn_cli.worlds.hardware import load_hardware

    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        port = s.getsockname()[1]  # closed again: nobody listens there
    hw = tmp_path / "lab.toml"
    hw.write_text(
        load_hardware("iiwa_stack")
        .with_values(
            {"bridge.host": "127.0.0.1", "bridge.port": port, "bridge.connect_timeout_s": 0.3}
        )
        .to_toml()
    )
    db = tmp_path / "s.db"
    assert runner.invoke(app, ["participant", "add", PID, "--db", str(db)]).exit_code == 0
    before = sorted(p.name for p in tmp_path.iterdir())
    args = ["--world", "ros", "--hardware", str(hw), "--db", str(db), "-p", PID, "--headless"]
    line = _one_line(runner.invoke(app, ["run", *args]), 1)
    assert line.startswith("colearn: error: --world ros: ") and str(port) in line, line
    assert sorted(p.name for p in tmp_path.iterdir()) == before  # no lock file left
    doctor = runner.invoke(app, ["doctor", "--hardware", str(hw), "--seconds", "0.2"])
    assert doctor.exit_code == 1
