"""The console with --world ros (the test rosbridge and its kinematic lab): the experimenter's
mark keys reach RosWorld.operator_mark, the robot's state is shown, and a watchdog stop is shown
plainly until space resumes (which acknowledges it to the world)."""

from __future__ import annotations

import json
import socket
from pathlib import Path

import pytest

from colearn_cli.core.protocol import load_protocol
from colearn_cli.live.participants import enrol
from colearn_cli.live.runner import RUNNING, WAITING, WATCHDOG, RunOptions, open_run
from colearn_cli.store import Store
from colearn_cli.tui.console import make_console
from tests.tui.console_setup import live_run
from tests.tui.console_setup import until as _until
from tests.worlds.lab_process import LabProcess

SIZE = (160, 50)
PID = "P-RC7T"
SLOW_END = {"limits.closure_s": 2.0, "outcome.fall_s": 1.0}  # no episode ends before its 2 s
# The test lab (rosbridge, arm, glove) runs in a process of its own (tests/worlds/lab_process.py),
# as the real driver and tracker do, and the robot's loop in the robot process: the console
# shares neither's GIL, so these tests hold the profile's real 300 ms quiet limit.


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


async def until(pilot, cond, timeout: float = 20.0) -> None:  # noqa: ANN001
    """console_setup.until, saying where the run was when it times out."""
    try:
        await _until(pilot, cond, timeout)
    except AssertionError:
        run = pilot.app.live
        rows = list(run.ops.db.query("SELECT episode, outcome, end_cause FROM episodes"))
        raise AssertionError(
            f"timed out: state {run.state}, episode {run.episode}, stage {run.stage}, "
            f"stored {rows}, stops {getattr(run.world, 'stop_log', None)}"
        ) from None


def silence_when_the_episode_starts(run, lab) -> None:
    """The tracker goes quiet the moment the next episode begins (the world's reset hands over
    to the secondary task): its stop falls inside that episode, however slow the console is."""
    source = run.world.task_source
    reset = source.reset

    def quiet_now() -> None:
        source.reset = reset
        lab.robot.glove_mode = "silent"
        reset()

    source.reset = quiet_now


@pytest.fixture
def ros_run(tmp_path: Path, request):
    episode_seconds = getattr(request, "param", 2.0)
    lab = LabProcess(updates=SLOW_END)
    (tmp_path / "hw.toml").write_text(lab.hw.to_toml())
    (tmp_path / "p.toml").write_text(
        f'name = "rc"\nextends = "thesis"\n[study]\nsets = 1\nset_seconds = 60.0\nepisode_seconds = {episode_seconds}\n'
        f"reset_seconds = 0.5\n[task]\ngame_port = {_free_port()}\n"
    )
    with Store(tmp_path / "r.db") as store:
        enrol(store, load_protocol(tmp_path / "p.toml"), PID)
    run = open_run(
        RunOptions(PID, db=tmp_path / "r.db", world="ros", hardware=str(tmp_path / "hw.toml"))
    )
    yield lab, run
    run.close()
    lab.close()


@pytest.mark.parametrize(
    "ros_run", [15.0], indirect=True
)  # long episodes: each one ends at its mark
async def test_the_mark_keys_reach_the_worlds_operator_mark(ros_run) -> None:
    lab, run = ros_run
    marks: list[str] = []
    mark = run.world.operator_mark
    run.world.operator_mark = lambda outcome: (marks.append(outcome), mark(outcome))[1]
    app = make_console(run)
    async with app.run_test(size=SIZE) as pilot:
        await until(pilot, lambda: run.state == WAITING and run.study.set_clock is not None)
        assert app.check_action("mark", ("success",))  # in the footer for --world ros
        await pilot.press("space")
        await until(pilot, lambda: run.in_episode and run.stage == "running")
        first = run.episode
        await pilot.press("s")
        assert marks == ["success"]
        await until(pilot, lambda: any(r["episode"] == first for r in app.rows))
        assert (
            next(r for r in app.rows if r["episode"] == first)["outcome"] == "success"
        )  # the mark decided
        await until(
            pilot, lambda: run.in_episode and run.stage == "running" and run.episode != first
        )
        second = run.episode
        await pilot.press("x")
        assert marks == ["success", "drop"]
        await until(pilot, lambda: any(r["episode"] == second for r in app.rows))
        assert next(r for r in app.rows if r["episode"] == second)["outcome"] == "failure"
        audit = [
            json.loads(r["detail_json"])
            for r in run.ops.db.query(
                "SELECT detail_json FROM audit_log WHERE action = 'operator_mark' ORDER BY id"
            )
        ]
        assert audit == [{"episode": first, "mark": "success"}, {"episode": second, "mark": "drop"}]
        assert "robot: " in str(app.query_one("#robot").render())


@pytest.mark.parametrize("ros_run", [15.0], indirect=True)  # the silence trips inside it
async def test_a_watchdog_stop_is_shown_and_space_acknowledges_it(ros_run) -> None:
    lab, run = ros_run
    acks: list[int] = []
    acknowledge = run.world.acknowledge
    run.world.acknowledge = lambda: (acks.append(1), acknowledge())[1]
    silence_when_the_episode_starts(run, lab)
    app = make_console(run)
    async with app.run_test(size=SIZE) as pilot:
        await until(pilot, lambda: run.state == WAITING and run.study.set_clock is not None)
        await pilot.press("space")
        await until(pilot, lambda: run.state == WATCHDOG)
        await pilot.pause(0.2)
        status = str(app.query_one("#status").render())
        assert "WATCHDOG STOP" in status and "tracking" in status
        robot = str(app.query_one("#robot").render())
        assert "WATCHDOG STOPPED THE ROBOT" in robot and "tracking" in robot
        pauses = list(run.ops.db.query("SELECT reason FROM pauses WHERE participant_id = ?", [PID]))
        assert [p["reason"] for p in pauses] == ["watchdog"]
        lab.robot.glove_mode = "ok"
        await pilot.press("space")
        assert acks == [1] and run.state == RUNNING
        n, stopped = len(app.rows), run.episode
        # the robot moves again: the next episode runs, and the experimenter's mark ends it
        await until(
            pilot, lambda: run.in_episode and run.stage == "running" and run.episode != stopped
        )
        await pilot.press("s")
        await until(pilot, lambda: len(app.rows) > n)
        assert app.rows[-1]["outcome"] == "success"
        await pilot.pause(0.2)
        assert "WATCHDOG" not in str(app.query_one("#robot").render())


async def test_the_mark_keys_are_not_offered_in_a_simulated_world(tmp_path: Path) -> None:
    run = live_run(tmp_path)
    try:
        app = make_console(run)
        async with app.run_test(size=SIZE) as pilot:
            await until(pilot, lambda: run.state == WAITING)
            assert not app.check_action("mark", ("success",))
            assert not app.query("#robot")
    finally:
        run.close()
