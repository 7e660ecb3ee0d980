"""`colearn run` refuses with one line and exit 2: unknown, finished, set out of range, busy, begun."""

from __future__ import annotations

from pathlib import Path

import pytest
from typer.testing import CliRunner

from colearn_cli.cli.main import app
from colearn_cli.live.runner import ParticipantLock
from colearn_cli.store import Store

runner = CliRunner()


@pytest.fixture
def db(added) -> Path:  # noqa: ANN001
    return added("P-7K3Q")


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


def _begun(db: Path) -> None:
    """P-7K3Q ran set 1 with a puller as fast as it runs, and stopped before set 2."""
    assert _run(db, "-p", "P-7K3Q").exit_code == 0
    with Store(db) as store:
        store.set_status("P-7K3Q", "running")
        store.conn.execute("DELETE FROM episodes WHERE set_index = 2")
        store.conn.execute("DELETE FROM sets WHERE set_index = 2")


def test_resume_without_flags_runs_as_the_run_that_stopped(db: Path) -> None:
    _begun(db)
    res = runner.invoke(app, ["run", "--db", str(db), "-p", "P-7K3Q", "--headless", "--resume"])
    assert res.exit_code == 0, res.output
    assert "resuming as the run ran: world events, human puller, speed 0" in res.output
    with Store(db) as store:
        humans = [s["human"] for s in store.db.query("SELECT human FROM sessions ORDER BY id")]
        assert store.participant("P-7K3Q")["status"] == "finished"
    assert humans == ["puller", "puller"]


def test_resume_with_another_human_is_one_line_naming_the_flag_for_a_fresh_one(db: Path) -> None:
    _begun(db)
    res = runner.invoke(
        app, ["run", "--db", str(db), "-p", "P-7K3Q", "--resume", "--human", "keyboard"]
    )
    line = _one_error_line(res)
    assert "--human keyboard" in line and "--human puller" in line and "--fresh-human" in line


def test_the_same_seed_gives_the_same_live_run(added) -> None:  # noqa: ANN001
    path = added("P-SEE1", "P-SEE2", name="seeds")
    tables = []
    for pid in ("P-SEE1", "P-SEE2"):
        res = _run(path, "-p", pid, "--seed", "7")
        assert res.exit_code == 0, res.output
        with Store(path) as store:
            tables.append(
                [
                    (e["outcome"], e["score"], e["strategy"], e["n_steps"], e["epsilon_after"])
                    for e in store.episodes(pid)
                ]
            )
            assert store.participant(pid)["seed"] == 7
    assert tables[0] == tables[1] and len(tables[0]) > 4


def test_a_seed_cannot_change_once_the_participant_has_run(db: Path) -> None:
    _begun(db)
    line = _one_error_line(_run(db, "-p", "P-7K3Q", "--resume", "--seed", "8"))
    assert "--seed 8" in line and "leave --seed out" in line


def test_participants_csv_says_which_human_and_world_a_live_participant_ran_with(
    db: Path, tmp_path: Path
) -> None:
    import csv

    assert _run(db, "-p", "P-7K3Q").exit_code == 0
    out = tmp_path / "export"
    res = runner.invoke(app, ["export", "--db", str(db), "--out", str(out)])
    assert res.exit_code == 0, res.output
    with (out / "participants.csv").open() as f:
        row = next(r for r in csv.DictReader(f) if r["participant"] == "P-7K3Q")
    assert (row["human"], row["world"], row["kind"]) == ("puller", "events", "live")
