"""The cross-world contract through ROS: the scripted participants of test_contract.py, sitting
at the kinematic test lab, and the same robot policies give the same outcomes, strategies and
liabilities when the episode runs over real roslibpy messages and the ROS world's inference.

The episode clock is shortened to 2.5 s (the robot's motions take about 1.3 s at the test lab's
speeds) so that the time-out case does not take 20 s of wall clock.
"""

from __future__ import annotations

import pytest

from colearn_cli.core.episode import run_episode
from colearn_cli.core.humans import HumanModel
from tests.worlds.rosbridge_server import Lab
from tests.worlds.scripted import Absent, Catcher, LateEntry, Puller, ScriptedRobot, Taker, policy

EPISODE_S = 2.5


def play(human: HumanModel, pol):
    lab = Lab(human=human, protocol_overrides={"episode_seconds": EPISODE_S})
    try:
        return run_episode(lab.world, ScriptedRobot(pol), lab.protocol, lab.world.rules)
    finally:
        lab.close()


def test_catcher_under_a_released_object_succeeds_with_s1():
    res = play(Catcher(), policy(approach="drop", transfer="open_full"))
    assert res.outcome == "success" and res.strategy == "S1", res.end_cause
    assert res.steps[-1].action == "open_full" and not res.steps[-1].observation.displaced


def test_puller_succeeds_with_s2_when_the_robot_lets_go_of_the_pull():
    res = play(
        Puller(),
        policy(approach="serve", transfer="wait", transfer_after={"pulled_closed": "open_full"}),
    )
    assert res.outcome == "success" and res.strategy == "S2", res.end_cause
    assert res.steps[-1].state == "pulled_closed" and res.steps[-1].action == "open_full"


def test_taker_succeeds_with_s3_from_a_half_open_hand():
    res = play(
        Taker(),
        policy(approach="serve", transfer="open_partial", transfer_after={"partly_open": "wait"}),
    )
    assert res.outcome == "success" and res.strategy == "S3", res.end_cause
    assert "open_full" not in [s.action for s in res.steps]


def test_opening_fully_with_no_hand_beneath_drops_the_object_robot_liable():
    res = play(Absent(), policy(approach="drop", transfer="open_full"))
    assert res.outcome == "failure" and res.end_cause == "dropped" and res.liability == "robot"
    assert res.score == -10


def test_a_hand_that_never_enters_times_out_human_liable():
    res = play(Absent(), policy(start="wait"))
    assert res.outcome == "failure" and res.end_cause == "timeout" and res.liability == "human"
    assert res.duration_s == pytest.approx(EPISODE_S, abs=0.25)  # the wall clock, polled at 100 Hz


def test_a_wait_ends_when_the_observation_changes():
    res = play(LateEntry(delay=0.5), policy(start="wait"))
    first = res.steps[0]
    assert first.state == "initial" and first.action == "wait"
    assert first.next_state == "in_ws"
    # it ended when the hand arrived, after the person set off at 0.5 s, before the 2 s timeout
    assert 0.5 < first.t_end < 2.0 - 0.05
