"""Findings 6-8 and 10 of the reliability audit: withdrawal leaves nothing of the ID, many
writers queue instead of crashing, a newer database is refused naming both versions, and a
read command never creates or upgrades a file."""

from __future__ import annotations

import hashlib
import json
import sqlite3
import subprocess
import sys
from pathlib import Path

import pytest
import sqlite_utils
from typer.testing import CliRunner

from colearn_cli.cli.main import app
from colearn_cli.store import Store
from colearn_cli.store.schema import SCHEMA_VERSION, migration_files, migrations

runner = CliRunner()
TINY = """name = "tiny"
extends = "thesis"
[study]
sets = 2
set_seconds = 10.0
"""


def _folder(path: Path) -> dict[str, str]:
    return {p.name: hashlib.sha256(p.read_bytes()).hexdigest() for p in sorted(path.iterdir())}


def _colearn(*args: str, cwd: Path | None = None) -> subprocess.CompletedProcess[str]:
    return subprocess.run(
        [sys.executable, "-m", "colearn_cli.cli.main", *args],
        capture_output=True,
        text=True,
        cwd=cwd,
        timeout=180,
    )


@pytest.fixture
def study(added) -> Path:  # noqa: ANN001
    return added("P-WXYZ", "P-KEEP", name="tiny", protocol=TINY)


def test_withdrawal_counts_what_it_deletes_and_leaves_nothing_of_the_id(study: Path) -> None:
    run = _colearn(
        "run", "-p", "P-WXYZ", "--human", "puller", "--speed", "0", "--headless", "--db", str(study)
    )
    assert run.returncode == 0, run.stderr
    with Store(study) as store:
        episodes = len(store.episodes("P-WXYZ"))
        sets = len(store.sets("P-WXYZ"))
    assert episodes > 0 and sets == 2
    res = runner.invoke(app, ["participant", "withdraw", "P-WXYZ", "--yes", "--db", str(study)])
    assert res.exit_code == 0, res.output
    with Store(study) as store:
        (detail,) = store.conn.execute(
            "SELECT detail_json FROM audit_log WHERE action = 'participant_withdrawn'"
        ).fetchone()
    deleted = json.loads(detail)["deleted_rows"]
    assert deleted["episodes"] == episodes and deleted["sets"] == sets  # counted before the delete
    # not in the database, its -wal and -shm, nor in any file's name or bytes in the folder
    for p in study.parent.iterdir():
        assert "P-WXYZ" not in p.name, p
        assert b"P-WXYZ" not in p.read_bytes(), p
    with Store(study, readonly=True) as store:
        assert store.participant("P-KEEP") is not None


def test_two_simulations_and_a_live_run_write_one_file(study: Path) -> None:
    tiny = str(study.parent / "tiny.toml")
    procs = [
        subprocess.Popen(
            [sys.executable, "-m", "colearn_cli.cli.main", *args, "--db", str(study)],
            stdout=subprocess.PIPE,
            stderr=subprocess.PIPE,
            text=True,
        )
        for args in (
            ["simulate", "-n", "2", "--profile", "puller", "--protocol", tiny, "--seed", "1", "-q"],
            ["simulate", "-n", "2", "--profile", "taker", "--protocol", tiny, "--seed", "2", "-q"],
            ["run", "-p", "P-WXYZ", "--human", "trainer", "--speed", "0", "--headless"],
        )
    ]
    for p in procs:
        out, err = p.communicate(timeout=180)
        assert p.returncode == 0, err
        assert "Traceback" not in err
    with Store(study, readonly=True) as store:
        kinds = [p["kind"] for p in store.participants()]
        assert kinds.count("simulated") == 4
        assert store.participant("P-WXYZ")["status"] == "finished"
        assert store.conn.execute("PRAGMA integrity_check").fetchone()[0] == "ok"


@pytest.mark.parametrize(
    "how",
    ["user_version", "migration"],
)
def test_a_database_from_a_newer_colearn_is_refused_by_every_command(study: Path, how: str) -> None:
    conn = sqlite3.connect(study)
    if how == "user_version":
        conn.execute("PRAGMA user_version = 999")
    else:
        conn.execute(
            "INSERT INTO _sqlite_migrations (migration_set, name, applied_at) VALUES ('colearn', '0999_future', 'x')"
        )
    conn.commit()
    conn.close()
    before = _folder(study.parent)
    out = study.parent / "out"
    for args in (
        ["participant", "list"],
        ["participant", "add", "P-NEWR"],
        ["export", "--out", str(out)],
        ["run", "-p", "P-KEEP", "--human", "puller", "--headless"],
        ["simulate", "-n", "1", "-q"],
    ):
        res = runner.invoke(app, [*args, "--db", str(study)])
        assert res.exit_code != 0, args
        line = res.stderr.strip()
        assert line.startswith("colearn: error: ") and "\n" not in line, (args, res.stderr)
        assert f"this colearn's {SCHEMA_VERSION}" in line and "newer" in line, line
        assert ("999" in line) if how == "user_version" else ("0999_future" in line)
    assert _folder(study.parent) == before


def test_read_commands_never_create_or_upgrade_a_file(study: Path, tmp_path: Path) -> None:
    for args in (
        ["participant", "list", "--db", str(tmp_path / "typo.db")],
        ["participant", "show", "P-WXYZ", "--db", str(tmp_path / "typo.db")],
        ["export", "--db", str(tmp_path / "typo.db"), "--out", str(tmp_path / "x")],
        ["report", "--db", str(tmp_path / "typo.db"), "--out", str(tmp_path / "y")],
        ["doctor", "--db", str(tmp_path / "typo.db")],
    ):
        res = runner.invoke(app, args)
        assert res.exit_code != 0 and "no such database" in res.stderr, (args, res.stderr)
    assert not any(p.name.startswith("typo.db") for p in tmp_path.iterdir())
    # a truncated file: refused in one line, and no -wal or -shm beside it
    cut = tmp_path / "cut.db"
    cut.write_bytes(study.read_bytes()[:3000])
    res = runner.invoke(app, ["participant", "list", "--db", str(cut)])
    assert res.exit_code != 0 and res.stderr.startswith("colearn: error: "), res.stderr
    assert sorted(p.name for p in tmp_path.iterdir() if p.name.startswith("cut")) == ["cut.db"]
    # an older file: a read command refuses to upgrade it; doctor --upgrade does
    old = tmp_path / "old.db"
    with sqlite3.connect(old, isolation_level=None) as conn:  # every migration but the last
        last = migration_files()[-1].stem
        migrations().apply(sqlite_utils.Database(conn), stop_before=last)
    conn.close()
    before = old.read_bytes()
    res = runner.invoke(app, ["participant", "list", "--all", "--db", str(old)])
    assert res.exit_code != 0 and "--upgrade" in res.stderr, res.stderr
    assert old.read_bytes() == before
    res = runner.invoke(app, ["doctor", "--db", str(old), "--upgrade"])
    assert res.exit_code == 0 and f"schema version {SCHEMA_VERSION}" in res.stdout, res.output
    res = runner.invoke(app, ["participant", "list", "--all", "--db", str(old)])
    assert res.exit_code == 0, res.stderr


def test_export_codebook_and_doctor_name_the_schema_version(study: Path, tmp_path: Path) -> None:
    res = runner.invoke(app, ["doctor", "--db", str(study)])
    assert res.exit_code == 0 and f"schema version {SCHEMA_VERSION}" in res.stdout
    res = runner.invoke(app, ["export", "--db", str(study), "--out", str(tmp_path / "e")])
    assert res.exit_code == 0, res.stderr
    import csv

    with (tmp_path / "e" / "codebook.csv").open() as f:
        rows = list(csv.DictReader(f))
    assert rows and {r["schema_version"] for r in rows} == {str(SCHEMA_VERSION)}
