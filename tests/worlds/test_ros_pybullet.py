"""The contract through ROS with physics behind it: the PyBullet world backs the test rosbridge.

The ROS world judges the object by inference (closure and glove); PyBullet knows it. Each
scripted participant must give the event world's verdict through roslibpy, and the physics
must agree with the inference soon after the episode ends.

PyBullet's joint speed is tripled here (and the ROS world's limits with it) so that an
episode takes about 3 s of wall clock instead of 6.
"""

from __future__ import annotations

import time

import pytest

pytest.importorskip("pybullet")

from colearn_cli.core.episode import run_episode
from colearn_cli.core.protocol import load_protocol
from colearn_cli.core.signals import (
    HELD_BY_HUMAN,
    ON_FLOOR,
    DetectRules,
    detect,
    is_dropped,
    is_success,
)
from colearn_cli.worlds.hardware import default_profile
from colearn_cli.worlds.ros import RosWorld
from tests.worlds.rosbridge_server import QUICK, RosbridgeServer
from tests.worlds.scripted import Absent, Catcher, Puller, ScriptedRobot, Taker, policy

pytestmark = pytest.mark.physics
FASTER = 3.0
# The physics lab steps PyBullet in this process, beside the world's receive thread; its C calls
# hold the interpreter, and on a loaded machine the world heard nothing for half a second (494 ms
# on CI), which the real robot process never sees (tests/worlds/test_ros_process.py). These
# tests are about the verdict through ROS, not the watchdog's timing (test_ros_watchdog.py).
LAB_MAY_LAG = {"watchdog.quiet_limit_s": 2.0, "watchdog.max_ee_jump_m": 0.5}


def play(human, pol, monkeypatch):
    import colearn_cli.worlds.pybullet_motion as pbm
    from tests.worlds.pybullet_lab import PyBulletLab

    monkeypatch.setattr(pbm, "JOINT_SPEED", pbm.JOINT_SPEED * FASTER)
    server = RosbridgeServer()
    hw = default_profile().with_values(
        {
            **QUICK,
            **LAB_MAY_LAG,
            "bridge.host": "127.0.0.1",
            "bridge.port": server.port,
            "limits.max_speed_m_s": 0.1 * FASTER,
            "limits.max_angular_speed_rad_s": 0.8 * FASTER,
        }
    )
    protocol = load_protocol("thesis").with_overrides({"hold_seconds": 0.2})
    lab = PyBulletLab(server, hw, protocol, human)
    world = RosWorld(protocol, hw, task_source=lab)
    try:
        result = run_episode(world, ScriptedRobot(pol), protocol, world.rules)
        rules = DetectRules.from_protocol(protocol)
        deadline = time.monotonic() + 5.0
        while time.monotonic() < deadline:  # the physics settles (the object falls, slides out)
            det = detect(lab.sig, rules)
            if is_success(det) or is_dropped(det):
                break
            time.sleep(0.02)
        return result, detect(lab.sig, rules).object_state, lab.actions
    finally:
        world.close()
        lab.close()
        server.close()


def test_catcher_under_a_released_object_succeeds_with_s1(monkeypatch):
    res, physics, actions = play(
        Catcher(), policy(approach="drop", transfer="open_full"), monkeypatch
    )
    assert res.outcome == "success" and res.strategy == "S1", res.end_cause
    assert physics == HELD_BY_HUMAN
    assert actions == ["go_to_human", "drop", "open_full"]


def test_puller_succeeds_with_s2_when_the_robot_lets_go_of_the_pull(monkeypatch):
    res, physics, _ = play(
        Puller(),
        policy(approach="serve", transfer="wait", transfer_after={"pulled_closed": "open_full"}),
        monkeypatch,
    )
    assert res.outcome == "success" and res.strategy == "S2", res.end_cause
    assert res.steps[-1].state == "pulled_closed"
    assert physics == HELD_BY_HUMAN


def test_taker_succeeds_with_s3_from_a_half_open_hand(monkeypatch):
    res, physics, _ = play(
        Taker(),
        policy(approach="serve", transfer="open_partial", transfer_after={"partly_open": "wait"}),
        monkeypatch,
    )
    assert res.outcome == "success" and res.strategy == "S3", res.end_cause
    assert physics == HELD_BY_HUMAN


def test_opening_fully_with_no_hand_beneath_drops_the_object_robot_liable(monkeypatch):
    res, physics, _ = play(Absent(), policy(approach="drop", transfer="open_full"), monkeypatch)
    assert res.outcome == "failure" and res.end_cause == "dropped" and res.liability == "robot"
    assert physics == ON_FLOOR
