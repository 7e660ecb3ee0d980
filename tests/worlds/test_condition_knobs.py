"""The robot's manner as protocol values (issue 14, item 2): what a patient and an impatient
robot differ in. Every knob is honoured by every world: set_off_s and hold_open_s by the one
episode stepper all worlds share, motion_speed by each world's motions, initial_preference by
the learner."""

from __future__ import annotations

import numpy as np
import pytest

from colearn_cli.core.agent import FlatQLearner, Hyper, PhaseQLearner, make_agent
from colearn_cli.core.episode import run_episode
from colearn_cli.core.protocol import ProtocolError, load_protocol
from colearn_cli.core.signals import DetectRules
from tests.worlds.scripted import Catcher, ScriptedRobot, policy

THESIS = load_protocol("thesis")
WORLDS = ["events", pytest.param("pybullet", marks=pytest.mark.physics)]


def make_world(name: str, protocol, human, seed: int = 0):
    world_rng, human_rng = np.random.default_rng(seed), np.random.default_rng(seed + 1)
    if name == "events":
        from colearn_cli.worlds.events import EventWorld

        return EventWorld(protocol, human, world_rng, human_rng)
    pytest.importorskip("pybullet")
    from colearn_cli.worlds.pybullet import make_pybullet_world

    return make_pybullet_world(protocol, human, world_rng, human_rng=human_rng)


def play(world_name: str, overrides: dict, pol=None):
    protocol = THESIS.with_overrides(overrides) if overrides else THESIS
    world = make_world(world_name, protocol, Catcher())
    try:
        robot = ScriptedRobot(pol or policy(approach="drop", transfer="open_full"))
        return run_episode(world, robot, protocol, DetectRules.from_protocol(protocol))
    finally:
        world.close()


def test_every_knob_has_a_unit_a_range_and_a_neutral_thesis_value():
    assert (THESIS.motion_speed, THESIS.set_off_s, THESIS.hold_open_s) == (1.0, 0.0, 0.0)
    assert THESIS.initial_preference == 0.0
    for key, bad in (("motion_speed", "1.5"), ("motion_speed", "0"), ("hold_open_s", "-1")):
        with pytest.raises(ProtocolError, match=f"{key} = .* is out of range"):
            THESIS.with_overrides({key: bad})


@pytest.mark.parametrize("world", WORLDS)
def test_set_off_s_keeps_the_robot_home_until_that_far_into_the_episode(world):
    eager = play(world, {})
    patient = play(world, {"set_off_s": 3.0})
    assert eager.outcome == patient.outcome == "success"
    go_eager, go_patient = eager.steps[0], patient.steps[0]
    assert go_eager.action == go_patient.action == "go_to_human"
    assert go_eager.t_end < 2.0
    # the decision is at once; the motion begins at 3 s and then takes its usual time
    assert go_patient.t_start < 0.5
    assert go_patient.t_end == pytest.approx(3.0 + (go_eager.t_end - go_eager.t_start), abs=0.15)


@pytest.mark.parametrize("world", WORLDS)
def test_hold_open_s_keeps_the_hand_closed_that_long_at_the_handover_pose(world):
    quick = play(world, {})
    held = play(world, {"hold_open_s": 2.5})
    assert quick.outcome == held.outcome == "success" and held.strategy == "S1"
    arrive_q, open_q = quick.steps[1], quick.steps[2]
    arrive_h, open_h = held.steps[1], held.steps[2]
    assert open_h.action == "open_full"
    # from arriving at the pose to the end: the hold plus the opening
    assert open_h.t_end - arrive_h.t_end == pytest.approx(
        2.5 + (open_q.t_end - arrive_q.t_end), abs=0.15
    )


def test_hold_open_s_does_not_hold_the_clock_past_the_episode_deadline():
    res = play("events", {"hold_open_s": 60.0})
    assert res.outcome == "failure" and res.end_cause == "timeout"
    assert res.steps[-1].t_end == pytest.approx(THESIS.episode_seconds, abs=1e-6)


@pytest.mark.parametrize("world", WORLDS)
def test_motion_speed_half_takes_twice_as_long_to_reach_the_handover_pose(world):
    full = play(world, {})
    half = play(world, {"motion_speed": 0.5})
    assert full.outcome == half.outcome == "success"

    def duration(res, k):
        return res.steps[k].t_end - res.steps[k].t_start

    # go_to_human sets off towards the same point in both (the approach aims at the hand,
    # which may have moved on by the time the slower robot gets there)
    assert duration(half, 0) / duration(full, 0) == pytest.approx(2.0, rel=0.1)
    assert duration(half, 2) > 1.3 * duration(full, 2)  # the hand opens slower (and the fall)


def test_motion_speed_slows_the_real_robots_commanded_speed_below_the_profile_limit():
    from colearn_cli.worlds.ros import RosWorld
    from tests.worlds.lab_process import LabProcess
    from tests.worlds.test_ros_motion import setpoint_steps

    # the lab (bridge, driver, tracker) in a process of its own, as in the field: sharing this
    # process's GIL, its glove went quiet for 791 ms at load 5 and the watchdog stopped the run
    lab = LabProcess()
    world = RosWorld(THESIS.with_overrides({"motion_speed": 0.5}), lab.hw)
    try:
        world.reset()
        lab.request("call", "server.received.clear")  # (lab.server.received is a copy here)
        world.start("go_to_human")
        sig = world.advance(lambda s: s.motion_done, timeout=20)
        assert sig.motion_done
        _, steps = setpoint_steps([m for _, m in lab.server.messages(lab.hw["arm.command_topic"])])
        limit = lab.hw["limits.max_speed_m_s"] / lab.hw["arm.command_rate_hz"]
        assert max(steps) <= 0.5 * limit + 1e-9
        assert max(steps) > 0.4 * limit  # it does move, at the slowed speed
    finally:
        world.close()
        lab.close()


def test_initial_preference_is_the_starting_p_s_of_both_palm_states():
    agent = PhaseQLearner(Hyper(initial_preference=4.0), np.random.default_rng(0))
    assert agent.preference("palm_up") == pytest.approx(4.0)
    assert agent.preference("palm_down") == pytest.approx(4.0)
    assert agent.value("approach", "palm_up", "drop") == pytest.approx(2.0)
    assert agent.value("start", "in_ws", "go_to_human") == 0.0  # other phases untouched
    flat = FlatQLearner(Hyper(initial_preference=-2.0), np.random.default_rng(0))
    drop = [flat.q[i] for i, (_, _, a) in enumerate(flat.entries) if a == "drop"]
    serve = [flat.q[i] for i, (_, _, a) in enumerate(flat.entries) if a == "serve"]
    assert set(drop) == {-1.0} and set(serve) == {1.0}
    from_file = make_agent(
        THESIS.with_overrides({"initial_preference": "-6"}), np.random.default_rng(0)
    )
    assert from_file.preference("palm_down") == pytest.approx(-6.0)
