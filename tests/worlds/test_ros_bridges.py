"""The key contract tests of issue 16 against a bridge with the laboratory as its client.

The laboratory (the simulated driver, hand controller and glove) runs in its own process as a
rosbridge client (ros_lab_client.py) on namespaced topics (/colearn_lab/...), and colearn is
pointed at the same bridge with a profile of those topics. Each test runs twice:

- `project-server`: against the project's test rosbridge (tests/worlds/rosbridge_server.py),
  which routes between its clients as rosbridge does; this always runs (CI proves the plumbing);
- `real-rosbridge` (marker `real_rosbridge`): against a real rosbridge_server with rosapi, at
  COLEARN_ROSBRIDGE=host:port or localhost:9090; skipped with its reason when none answers.
  `pytest -m real_rosbridge` runs only this tier; docs/ros.md says how to start a bridge.
"""

from __future__ import annotations

import os
import socket
import time
from collections.abc import Iterator
from typing import Any

import pytest
import typer
from typer.testing import CliRunner

from colearn_cli.core import signals as sg
from colearn_cli.core.protocol import load_protocol
from colearn_cli.core.signals import detect
from colearn_cli.worlds.base import WorldError
from colearn_cli.worlds.ros import RosWorld
from tests.worlds.lab_process import LabProcess
from tests.worlds.ros_lab_client import NAMESPACE
from tests.worlds.test_ros_watchdog import (
    _assert_stopped_in_time,
    _expect_abort,
    _moving,
    _progress,
    _setpoints,
)

DEFAULT_BRIDGE = "localhost:9090"
#: the lab's streams: 15 messages within the 300 ms quiet limit; as a client the lab does twice
#: the work per message (and, on the project's server, the server's too in the same process)
RATE_HZ = 50.0
#: QUICK runs the arm at 1 m/s, four times the profile's 0.25: the end-effector jump limit
#: scales with it (0.05 m at 1 m/s is one late 50 ms tick of a lab or a bridge on a loaded
#: machine; none of these tests is about a jump)
UPDATES = {"watchdog.max_ee_jump_m": 0.2}
SLOW = {"limits.max_speed_m_s": 0.1}  # a slow motion, so a fault hits it under way


def real_bridge() -> tuple[str, int]:
    """The real rosbridge to test against, or the tier is skipped with the reason."""
    where = os.environ.get("COLEARN_ROSBRIDGE", "") or DEFAULT_BRIDGE
    host, _, port = where.rpartition(":")
    if not host or not port.isdigit():
        pytest.skip(f"COLEARN_ROSBRIDGE={where!r} is not host:port")
    try:
        socket.create_connection((host, int(port)), timeout=0.5).close()
    except OSError:
        pytest.skip(
            f"no rosbridge answers at {where}; set COLEARN_ROSBRIDGE=host:port to run this tier"
        )
    return host, int(port)


@pytest.fixture(
    scope="module",
    params=[
        pytest.param("project", id="project-server"),
        pytest.param("real", id="real-rosbridge", marks=pytest.mark.real_rosbridge),
    ],
)
def bench(request: pytest.FixtureRequest) -> Iterator[tuple[str, LabProcess]]:
    """The laboratory process, a client of the project's test server (started in that process)
    or of the real bridge; one for the module, restored between tests."""
    if request.param == "real":
        host, port = real_bridge()
        try:
            lab = LabProcess(UPDATES, bridge=(host, port), namespace=NAMESPACE, rate_hz=RATE_HZ)
        except (RuntimeError, EOFError, OSError) as exc:
            pytest.skip(f"something listens at {host}:{port} but no rosbridge answered: {exc}")
    else:
        lab = LabProcess(UPDATES, as_client=True, namespace=NAMESPACE, rate_hz=RATE_HZ)
    yield request.param, lab
    lab.close()


class BridgeLab:
    """One test's view of the bench: the lab, its profile, and the world the test makes."""

    def __init__(self, kind: str, bench: LabProcess) -> None:
        self.kind = kind
        self.robot = bench.robot
        self.server = bench.server if kind == "project" else None  # a real bridge has no backdoor
        self.hw = bench.hw
        self.protocol = load_protocol("thesis")
        self.world: Any = None

    def make_world(self, updates: dict | None = None, **kw: Any) -> RosWorld:
        self.world = RosWorld(self.protocol, self.hw.with_values(updates or {}), **kw)
        return self.world


@pytest.fixture
def lab(bench: tuple[str, LabProcess]) -> Iterator[BridgeLab]:
    kind, process = bench
    process.robot.restore()
    view = BridgeLab(kind, process)
    yield view
    if view.world is not None:
        view.world.close()


def done(s: Any) -> bool:
    return bool(s.motion_done)


# ---------------------------------------------------------------- finding 1: the S1 sequence
def _hand_over_with_open_full(lab: BridgeLab) -> None:
    """An S1 handover: the robot serves, the hand is at the object, the robot opens fully."""
    w = lab.world
    w.start("go_to_human")
    w.advance(done, timeout=10)
    w.start("serve")
    w.advance(done, timeout=10)
    lab.robot.glove_at_robot_hand(palm_up=True)
    w.start("open_full")
    sig = w.advance(lambda s: sg.is_success(detect(s, w.rules)), timeout=5)
    assert sg.is_success(detect(sig, w.rules))


def test_a_hand_lingering_at_the_open_hand_during_the_move_home_does_not_mark_the_next_episode(
    lab: BridgeLab,
) -> None:
    """Issue 16, finding 1: after an open_full success the human's hand stays where the object
    was handed over while the robot goes home with its hand still reading open. Nothing seen
    during that reset may mark the new episode: it starts with the robot holding the object."""
    w = lab.make_world()
    w.reset()
    _hand_over_with_open_full(lab)
    sig = w.reset()  # the glove stays at the hand-over point; the hand still reads open at first
    det = detect(sig, w.rules)
    assert not sg.is_success(det)
    assert det.object_state == sg.HELD_BY_ROBOT
    sig = w.advance(lambda s: False, timeout=0.2)  # and it stays that way
    assert detect(sig, w.rules).object_state == sg.HELD_BY_ROBOT
    # the next handover is judged on its own
    _hand_over_with_open_full(lab)


# ---------------------------------------------------------------- finding 2: a stop never moves
def test_losing_the_arm_state_pauses_the_set_points_and_never_moves_the_arm_back(
    lab: BridgeLab,
) -> None:
    """Issue 16, finding 2: the arm state goes quiet during go_to_human. No set-point goes out
    once it is stale (pause_after_s), and the hold is the last commanded set-point, so the arm
    (which kept following the commands) is never sent back to the 300 ms old measured pose."""
    lab.make_world(SLOW).reset()
    _moving(lab)
    lab.world.advance(lambda s: False, timeout=0.2)  # well under way
    t_silent = lab.world.clock()
    n_before = len(lab.robot.accepted)
    lab.robot.arm_silent = True
    _expect_abort(lab, "robot state: quiet")
    time.sleep(0.1)
    after = [k for t, k, _ in _setpoints(lab, since=t_silent)]
    pause, rate = lab.hw["watchdog.pause_after_s"], lab.hw["arm.command_rate_hz"]
    assert after.count("setpoint") <= pause * rate + 2  # not the 15 of the whole quiet limit
    progress = _progress(lab, [p for _, p in lab.robot.accepted[n_before - 1 :]])
    assert all(b >= a - 1e-9 for a, b in zip(progress, progress[1:])), progress
    assert lab.world.paused_ticks > 0


# ---------------------------------------------------------------- finding 6: a refused type
def test_a_command_type_ros_has_otherwise_is_refused_before_any_motion(lab: BridgeLab) -> None:
    """Finding 6: the driver subscribes geometry_msgs/PoseStamped, the profile says
    iiwa_msgs/CartesianPose. rosbridge_suite refuses the advertise, but only in its own log:
    it sends the client nothing (its Protocol.log writes to the node's log; it has no status
    messages), so colearn cannot wait to be told. What stops the run is colearn's comparison
    with rosapi's types before the first motion: one line naming the topic, both types and what
    is allowed, and nothing reaches the driver."""
    topic = lab.hw["arm.command_topic"]
    accepted = len(lab.robot.accepted)
    published = len(lab.server.messages(topic)) if lab.server is not None else 0
    w = lab.make_world(
        {"arm.driver": "other", "arm.command_type": "iiwa_msgs/CartesianPose"}, wait_first_s=1.0
    )
    with pytest.raises(WorldError) as info:
        w.reset()
    cause = info.value.cause
    assert "\n" not in cause, cause
    assert (
        f"arm command {topic} is geometry_msgs/PoseStamped in ROS but the profile says "
        "iiwa_msgs/CartesianPose" in cause
    ), cause
    assert "allowed: geometry_msgs/PoseStamped" in cause
    assert not [k for _, k, _ in w.commands if k == "setpoint"]
    if lab.server is not None:
        # the project's server, as rosbridge, logged the refusal and told the client nothing
        assert any(f"Tried to register topic {topic}" in t for t in lab.server.log)
        assert w.stops.refused is None
        assert len(lab.server.messages(topic)) == published  # not one publish got through
    time.sleep(0.2)
    assert len(lab.robot.accepted) == accepted  # the driver got nothing


# ---------------------------------------------------------------- finding 5: doctor via rosapi
def test_doctor_compares_every_topic_type_with_what_rosapi_reports(
    lab: BridgeLab, tmp_path: Any
) -> None:
    """Finding 5: the driver publishes its state as geometry_msgs/PoseStamped; a profile that
    says sensor_msgs/JointState is not ready: doctor names the topic, both types, and what is
    allowed (rosapi's type); rosbridge's refusal of the subscription is in its log only."""
    from colearn_cli.cli import calibrate, doctor

    app = typer.Typer()
    calibrate.register(app)
    doctor.register(app)
    topic = lab.hw["arm.state_topic"]
    path = tmp_path / "wrong.toml"
    path.write_text(lab.hw.with_values({"arm.state_type": "sensor_msgs/JointState"}).to_toml())
    res = CliRunner().invoke(
        app, ["doctor", "--world", "ros", "--hardware", str(path), "--seconds", "0.5"]
    )
    assert res.exit_code == 1, res.output
    assert (
        f"arm state: ROS has {topic} as geometry_msgs/PoseStamped but the profile says "
        "sensor_msgs/JointState; allowed: geometry_msgs/PoseStamped" in res.output
    )
    assert "MISSING:" in res.output


# ---------------------------------------------------------------- the watchdog: a silent glove
def test_the_tracker_stopping_stops_the_arm_and_aborts(lab: BridgeLab) -> None:
    lab.make_world(SLOW).reset()
    _moving(lab)
    lab.robot.glove_mode = "silent"
    err = _expect_abort(lab, "tracking: quiet")
    assert "watchdog" in err.cause
    _assert_stopped_in_time(lab)
