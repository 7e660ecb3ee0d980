"""A watchdog stop on the real robot, through the runner: the episode is aborted, the set pauses
(a stored 'watchdog' pause), the stop goes into the audit log, and only the experimenter's resume
(which acknowledges the stop to the world) lets the study go on. Headless, the run ends with
exit code 3 and `--resume` continues. Against the test rosbridge and its kinematic lab."""

from __future__ import annotations

import json
import socket
import threading
import time
from collections.abc import Callable
from pathlib import Path

import pytest
from typer.testing import CliRunner

from colearn_cli.core.protocol import load_protocol
from colearn_cli.live.participants import enrol
from colearn_cli.live.runner import PAUSED, RUNNING, WATCHDOG, RunOptions, open_run
from colearn_cli.store import Store
from colearn_cli.worlds.base import WorldError
from tests.worlds.rosbridge_server import Lab

PID = "P-WD7K"


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def _until(cond: Callable[[], bool], timeout: float = 15.0) -> None:
    end = time.monotonic() + timeout
    while not cond():
        if time.monotonic() > end:
            raise AssertionError("timed out")
        time.sleep(0.01)


#: a slow hand and a slow fall: no episode ends before its 2 s are up (a drop takes longer), so
#: a stop 0.3 s after the tracker goes quiet always falls inside the episode it was meant for
SLOW_END = {"limits.closure_s": 2.0, "outcome.fall_s": 1.0}


@pytest.fixture
def lab(tmp_path: Path):
    lab = Lab(world=False, updates=SLOW_END)
    (tmp_path / "hw.toml").write_text(lab.hw.to_toml())
    lab.tmp = tmp_path
    yield lab
    lab.close()


def _enrol(tmp_path: Path, set_seconds: float) -> Path:
    (tmp_path / "p.toml").write_text(
        f'name = "wd"\nextends = "thesis"\n[study]\nsets = 1\nset_seconds = {set_seconds}\nepisode_seconds = 2.0\n'
        f"reset_seconds = 0.5\n[task]\ngame_port = {_free_port()}\n"
    )
    db = tmp_path / "r.db"
    with Store(db) as store:
        enrol(store, load_protocol(tmp_path / "p.toml"), PID)
    return db


def silence_when_the_episode_starts(run, lab) -> None:
    """The tracker goes quiet the moment the next episode begins (the world's reset hands over
    to the secondary task), so that its stop falls inside that episode."""
    source = run.world.task_source
    reset = source.reset

    def quiet_now() -> None:
        source.reset = reset
        lab.robot.glove_mode = "silent"
        reset()

    source.reset = quiet_now


def _audit(run, action: str) -> list[dict]:
    rows = run.ops.db.query(
        "SELECT detail_json FROM audit_log WHERE participant_id = ? AND action = ? ORDER BY id",
        [PID, action],
    )
    return [json.loads(r["detail_json"]) for r in rows]


def _episodes(run) -> list[dict]:
    return list(
        run.ops.db.query(
            "SELECT episode, outcome, end_cause FROM episodes WHERE participant_id = ?"
            " ORDER BY episode",
            [PID],
        )
    )


def test_a_watchdog_stop_pauses_the_set_until_the_experimenter_resumes(lab) -> None:
    db = _enrol(lab.tmp, 60.0)
    run = open_run(RunOptions(PID, db=db, world="ros", hardware=str(lab.tmp / "hw.toml")))
    acks: list[str | None] = []
    acknowledge = run.world.acknowledge

    def counted() -> None:
        acks.append(run.world.awaiting_experimenter)
        acknowledge()

    run.world.acknowledge = counted
    thread = threading.Thread(target=run.run, daemon=True)
    thread.start()
    try:
        _until(lambda: run.study.set_clock is not None)
        silence_when_the_episode_starts(run, lab)  # the tracker hangs mid-episode
        assert run.start()
        _until(lambda: run.state == WATCHDOG)
        episode = run.episode
        stored = _episodes(run)
        assert stored[-1]["episode"] == episode and stored[-1]["outcome"] == "aborted"
        assert stored[-1]["end_cause"].startswith("aborted: watchdog: tracking")
        assert run.watchdog_cause is not None and run.watchdog_cause.startswith(
            "watchdog: tracking"
        )
        pauses = list(run.ops.db.query("SELECT * FROM pauses WHERE participant_id = ?", [PID]))
        assert [p["reason"] for p in pauses] == ["watchdog"]
        assert pauses[0]["started_mono"] is not None and pauses[0]["started_wall"] is not None
        assert pauses[0]["ended_mono"] is None
        stops = _audit(run, "watchdog_stop")
        assert (
            len(stops) == 1 and stops[0]["episode"] == episode and "tracking" in stops[0]["cause"]
        )
        assert stops[0]["stop_commanded_mono"] >= stops[0]["detected_mono"]
        assert run.world.awaiting_experimenter is not None

        lab.robot.glove_mode = "ok"  # the tracker is back: still nothing moves by itself
        left = run.set_left()
        commands = len(run.world.commands)
        time.sleep(0.4)
        assert run.state == WATCHDOG and len(_episodes(run)) == len(stored) and not run.in_episode
        assert run.set_left() == left  # the set clock stands still
        assert len(run.world.commands) == commands
        assert acks == []

        assert run.start()  # the experimenter resumes: space in the console
        assert run.state == RUNNING and len(acks) == 1 and "tracking" in (acks[0] or "")
        assert run.watchdog_cause is None and run.world.awaiting_experimenter is None
        _until(lambda: len(_episodes(run)) > len(stored))
        after = _episodes(run)[len(stored)]
        assert after["outcome"] in ("success", "failure")  # the study went on
        pauses = list(run.ops.db.query("SELECT * FROM pauses WHERE participant_id = ?", [PID]))
        assert pauses[0]["ended_mono"] >= pauses[0]["started_mono"]
        assert [a["cause"] for a in _audit(run, "watchdog_acknowledged")] == [
            run_cause for run_cause in acks
        ]
    finally:
        run.close()
    assert not thread.is_alive()


def test_a_stop_while_paused_is_acknowledged_by_the_resume_and_costs_no_episode(lab) -> None:
    db = _enrol(lab.tmp, 60.0)
    run = open_run(RunOptions(PID, db=db, world="ros", hardware=str(lab.tmp / "hw.toml")))
    thread = threading.Thread(target=run.run, daemon=True)
    thread.start()
    try:
        _until(lambda: run.study.set_clock is not None)
        assert run.start()
        _until(lambda: run.in_episode)
        assert run.pause()
        _until(lambda: run.state == PAUSED)
        n = len(_episodes(run))
        lab.robot.glove_mode = (
            "silent"  # the participant leaves the capture volume during the pause
        )
        _until(lambda: run.pending_watchdog() is not None)
        lab.robot.glove_mode = "ok"
        assert run.start()
        assert run.world.awaiting_experimenter is None
        _until(lambda: len(_episodes(run)) > n)
        assert not _episodes(run)[n]["end_cause"].startswith("aborted: watchdog")
        assert len(_audit(run, "watchdog_acknowledged")) == 1
    finally:
        run.close()
    with Store(db) as store:  # the stop outside an episode is in the audit log too
        rows = list(
            store.db.query("SELECT detail_json FROM audit_log WHERE action = 'watchdog_stop'")
        )
    assert len(rows) == 1 and "tracking" in json.loads(rows[0]["detail_json"])["cause"]


def test_an_unacknowledged_stop_makes_the_runs_reset_raise_instead_of_waiting_unseen() -> None:
    lab = Lab()
    try:
        world = lab.world
        world.wait_for_acknowledge = False  # as colearn run sets it
        world.reset()
        lab.robot.glove_mode = "silent"
        _until(lambda: world.awaiting_experimenter is not None)
        lab.robot.glove_mode = "ok"
        with pytest.raises(WorldError, match="^watchdog: tracking"):
            world.reset()
        world.acknowledge()
        assert world.awaiting_experimenter is None
        assert world.reset().motion_done
    finally:
        lab.close()


def test_headless_a_watchdog_stop_ends_the_run_with_exit_3_and_resume_goes_on(lab) -> None:
    from colearn_cli.cli.main import app

    db = _enrol(lab.tmp, 3.0)
    topic = lab.hw["bridge.action_topic"]

    def trip_once_the_robot_acts() -> None:
        _until(lambda: bool(lab.server.messages(topic)), timeout=30)
        lab.robot.glove_mode = "silent"

    tripper = threading.Thread(target=trip_once_the_robot_acts, daemon=True)
    tripper.start()
    args = [
        "run",
        "--participant",
        PID,
        "--world",
        "ros",
        "--hardware",
        str(lab.tmp / "hw.toml"),
        "--headless",
        "--db",
        str(db),
    ]
    res = CliRunner().invoke(app, args)
    tripper.join(5)
    assert res.exit_code == 3, res.output
    assert "watchdog stopped the robot: watchdog: tracking" in res.output
    assert f"continue with `colearn run --participant {PID} --resume`" in res.output
    with Store(db) as store:
        assert store.participant(PID)["status"] != "finished"
        eps = list(store.db.query("SELECT end_cause FROM episodes"))
        pauses = list(store.db.query("SELECT reason, ended_mono FROM pauses"))
        stops = list(
            store.db.query("SELECT detail_json FROM audit_log WHERE action = 'watchdog_stop'")
        )
    assert eps[-1]["end_cause"].startswith("aborted: watchdog: tracking")
    assert [p["reason"] for p in pauses] == ["watchdog"] and pauses[0]["ended_mono"] is not None
    assert len(stops) == 1

    lab.robot.glove_mode = "ok"  # fixed; the experimenter decides to go on
    res = CliRunner().invoke(app, [*args, "--resume"])
    assert res.exit_code == 0, res.output
    assert "finished" in res.output
