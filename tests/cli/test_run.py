"""`colearn run` refuses with one line and exit 2: unknown, finished, set out of range, busy, begun."""

from __future__ import annotations

from pathlib import Path

import pytest
from typer.testing import CliRunner

from colearn_cli.cli.main import app
from colearn_cli.live.runner import ParticipantLock
from colearn_cli.store import Store

runner = CliRunner()

TINY = """name = "tiny"
extends = "thesis"
[study]
sets = 2
set_seconds = 30.0
reset_seconds = 1.0
"""


@pytest.fixture
def db(tmp_path: Path) -> Path:
    proto = tmp_path / "tiny.toml"
    proto.write_text(TINY)
    path = tmp_path / "s.db"
    res = runner.invoke(
        app, ["participant", "add", "P-7K3Q", "--protocol", str(proto), "--db", str(path)]
    )
    assert res.exit_code == 0, res.output
    return path


def _run(db: Path, *args: str):
    return runner.invoke(
        app, ["run", "--db", str(db), "--headless", "--human", "puller", "--speed", "0", *args]
    )


def _one_error_line(res) -> str:
    assert res.exit_code == 2, res.output
    lines = [l for l in res.output.splitlines() if l.strip()]
    assert len(lines) == 1, res.output
    return lines[0]


def test_a_headless_run_goes_through_every_set_and_marks_the_participant_finished(db: Path) -> None:
    res = _run(db, "-p", "P-7K3Q")
    assert res.exit_code == 0, res.output
    assert "finished" in res.output.splitlines()[-2:][0] or "finished" in res.output
    with Store(db) as store:
        assert store.participant("P-7K3Q")["status"] == "finished"
        assert [s["status"] for s in store.sets("P-7K3Q")] == ["finished", "finished"]
        assert store.conn.execute("SELECT COUNT(*) FROM live_episodes").fetchone()[0] == 0


def test_an_unknown_participant(db: Path) -> None:
    assert "unknown participant P-NOPE" in _one_error_line(_run(db, "-p", "P-NOPE"))


def test_a_participant_who_finished(db: Path) -> None:
    assert _run(db, "-p", "P-7K3Q").exit_code == 0
    assert "has finished every set" in _one_error_line(_run(db, "-p", "P-7K3Q", "--resume"))


def test_a_set_out_of_range(db: Path) -> None:
    assert "--set 3 is out of range; allowed: 1..2" in _one_error_line(
        _run(db, "-p", "P-7K3Q", "--set", "3")
    )


def test_a_participant_busy_in_another_run(db: Path) -> None:
    lock = ParticipantLock(db, "P-7K3Q")
    lock.acquire()
    try:
        line = _one_error_line(_run(db, "-p", "P-7K3Q"))
    finally:
        lock.release()
    assert "busy" in line and "P-7K3Q" in line


def test_a_begun_participant_needs_resume_or_a_set(db: Path) -> None:
    assert _run(db, "-p", "P-7K3Q", "--set", "1").exit_code == 0  # set 1, then set 2
    with Store(db) as store:
        store.set_status("P-7K3Q", "running")
        store.conn.execute("DELETE FROM sets WHERE set_index = 2")
    assert "--resume" in _one_error_line(_run(db, "-p", "P-7K3Q"))


def test_the_keyboard_human_needs_the_console(db: Path) -> None:
    res = runner.invoke(app, ["run", "--db", str(db), "-p", "P-7K3Q", "--headless"])
    assert "keyboard" in _one_error_line(res)


def test_an_unknown_world_or_human(db: Path) -> None:
    assert "--world" in _one_error_line(_run(db, "-p", "P-7K3Q", "--world", "mars"))
    res = runner.invoke(
        app, ["run", "--db", str(db), "-p", "P-7K3Q", "--headless", "--human", "nobody"]
    )
    assert "unknown human" in _one_error_line(res)
