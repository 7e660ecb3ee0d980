"""The PyBullet world's physics: reach, release, pull, palm, the button stage, determinism.

DIRECT mode; one world per module, reset between tests (a world is built in ~0.3 s, an
episode's worth of physics runs in well under a second).
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from colearn_cli.core.humans import AT_HUMAN, HumanModel, Intent, Perception
from colearn_cli.core.protocol import load_protocol
from colearn_cli.core.signals import (
    FLOOR,
    HELD_BY_BOTH,
    HELD_BY_HUMAN,
    HELD_BY_ROBOT,
    HUMAN_HAND,
    ON_FLOOR,
    RESTING,
    ROBOT_HAND,
    RUNNING,
    detect,
)
from tests.worlds.scripted import Absent, Catcher, Puller, Taker

pb = pytest.importorskip("pybullet")
from colearn_cli.worlds import pybullet as pw  # noqa: E402

pytestmark = pytest.mark.physics
P = load_protocol("thesis")


class Holder(HumanModel):
    """Grasps the object once the robot is there (palm down) and holds it, pulling if told."""

    name = "holder"

    def __init__(self, pull: bool = True, palm_up: bool = False) -> None:
        self.pull, self.palm_up = pull, palm_up

    def begin_episode(self, rng: np.random.Generator) -> None:
        return None

    def reaction_time(self, rng: np.random.Generator) -> float:
        return 0.2

    def act(self, p: Perception, t: float) -> Intent:
        there = p.task_stage == RUNNING and p.robot_location == AT_HUMAN
        return Intent(
            hand_in_ws=p.task_stage == RUNNING,
            palm_up=self.palm_up,
            grasp=there,
            pull=there and self.pull,
            hold_button=False,
        )

    def end_episode(self, score: float) -> None:
        return None


class Lapse(Catcher):
    """Stops tracking the asteroid at once."""

    def act(self, p: Perception, t: float) -> Intent:
        base = super().act(p, t)
        return Intent(
            hand_in_ws=base.hand_in_ws,
            palm_up=True,
            tracking=p.task_stage != RUNNING,
            hold_button=False,
        )


@pytest.fixture(scope="module")
def world():
    w = pw.make_pybullet_world(P, Absent(), 7)
    yield w
    w.close()


def begin(world, human: HumanModel):
    """A fresh episode with `human`, through the button stage."""
    world.human = human
    world.reset()
    sig = world.advance(lambda s: s.task.stage == RUNNING, 30.0)
    assert sig.task.stage == RUNNING
    return sig


def act(world, action: str, timeout: float = 6.0):
    world.start(action)
    sig = world.advance(lambda s: s.motion_done, timeout)
    assert sig.motion_done, action
    return sig


def state(world, sig=None):
    return detect(sig or world.signals(), world.rules)


def test_ik_reaches_every_handover_pose_within_millimetres(world):
    lo, hi = pw.TCP_REACH_LO, pw.TCP_REACH_HI
    targets = [pw.HOME_TCP, pw.HANDOVER_TCP] + [
        (x, y, z) for x in (lo[0], hi[0]) for y in (lo[1], 0.0, hi[1]) for z in (lo[2], hi[2])
    ]
    for tcp in targets:
        for orientation in (None, "drop", "serve"):
            r = world.reach(tcp, orientation)
            assert r.position_error_m < 0.003, (tcp, orientation, r)
            assert r.rotation_error_rad < 0.02, (tcp, orientation, r)


def test_reset_puts_the_robot_home_holding_the_object_and_the_hand_outside(world):
    world.human = Absent()
    sig = world.reset()
    det = state(world, sig)
    assert sig.task.stage == "button" and sig.closure == 1.0
    assert det.object_state == HELD_BY_ROBOT and not det.hand_in_ws
    assert sig.ee_displacement_m < 0.005


def test_the_episode_clock_starts_when_the_bar_is_full_and_the_button_released(world):
    world.human = Absent()
    t_reset = world.reset().t
    sig = world.advance(lambda s: s.task.stage == RUNNING, 30.0)
    # the robot home (reset_seconds, as in the event world), the button pressed after a
    # reaction, held for hold_seconds, released after another reaction
    assert sig.t - t_reset >= P.reset_seconds + P.hold_seconds
    assert sig.t - t_reset <= P.reset_seconds + P.hold_seconds + 2.0


def test_a_motion_takes_simulated_time_and_reports_completion(world):
    begin(world, Absent())
    t = world.now()
    world.start("go_to_human")
    assert not world.signals().motion_done
    sig = world.advance(lambda s: s.motion_done, 6.0)
    assert sig.motion_done and sig.t - t > 0.3
    assert world.reaches[-1].position_error_m < 0.003


def test_the_object_falls_to_the_floor_when_opened_fully_with_no_hand(world):
    begin(world, Absent())
    act(world, "go_to_human")
    act(world, "drop")
    world.start("open_full")
    sig = world.advance(lambda s: state(world, s).object_state == ON_FLOOR, 4.0)
    assert FLOOR in sig.object_contacts and state(world, sig).object_state == ON_FLOOR
    assert sig.closure == 0.0


def test_a_palm_up_hand_beneath_catches_the_dropped_object(world):
    begin(world, Catcher())
    act(world, "go_to_human")
    act(world, "drop")
    world.start("open_full")
    sig = world.advance(lambda s: state(world, s).object_state in (HELD_BY_HUMAN, ON_FLOOR), 4.0)
    assert state(world, sig).object_state == HELD_BY_HUMAN
    assert sig.object_contacts == frozenset({HUMAN_HAND})


def test_served_and_released_the_object_rests_on_the_open_palm_until_it_rolls_off(world):
    begin(world, Absent())
    act(world, "go_to_human")
    act(world, "serve")
    act(world, "open_full")
    roll_at = world.losses.roll_at  # drawn from the world's stream as the hand came open
    assert world.now() < roll_at < math.inf
    sig = world.advance(lambda s: False, max(0.0, roll_at - world.now() - 0.05))
    assert state(world, sig).object_state == RESTING and ROBOT_HAND in sig.object_contacts
    sig = world.advance(lambda s: state(world, s).object_state == ON_FLOOR, 2.0)
    assert state(world, sig).object_state == ON_FLOOR  # nobody beneath: it fell to the floor


def test_palm_normal_follows_the_hand_up_or_down(world):
    sig = begin(world, Catcher())
    sig = world.advance(lambda s: False, 1.5)
    assert sig.palm_normal[2] > 0.99 and state(world, sig).palm_up and state(world, sig).hand_in_ws
    sig = begin(world, Puller())
    sig = world.advance(lambda s: False, 1.5)
    assert sig.palm_normal[2] < -0.99 and not state(world, sig).palm_up
    assert math.isclose(float(np.linalg.norm(sig.palm_normal)), 1.0, abs_tol=1e-6)


def test_a_pull_on_the_closed_hand_displaces_it_beyond_the_threshold_and_keeps_the_object(world):
    begin(world, Holder(pull=True))
    act(world, "go_to_human")
    act(world, "drop")
    sig = world.advance(lambda s: s.ee_displacement_m > 2 * P.displacement_m, 3.0)
    assert sig.human_grasping and sig.closure == 1.0
    assert sig.ee_displacement_m > P.displacement_m and state(world, sig).displaced
    sig = world.advance(lambda s: False, 1.0)  # the closed hand holds on: no handover by pulling
    assert state(world, sig).object_state == HELD_BY_BOTH and state(world, sig).displaced


def test_a_pull_slides_the_object_out_of_a_partly_open_hand(world):
    begin(world, Taker())
    act(world, "go_to_human")
    act(world, "serve")
    act(world, "open_partial")
    sig = world.signals()
    assert sig.closure == pytest.approx(P.partial_closure) and state(world, sig).partly_open
    sig = world.advance(lambda s: state(world, s).object_state == HELD_BY_HUMAN, 3.0)
    assert state(world, sig).object_state == HELD_BY_HUMAN and ROBOT_HAND not in sig.object_contacts
    assert not state(world, sig).displaced


def test_holding_without_pulling_neither_displaces_nor_takes(world):
    begin(world, Holder(pull=False))
    act(world, "go_to_human")
    act(world, "serve")
    sig = world.advance(lambda s: s.human_grasping, 2.0)
    assert sig.human_grasping
    sig = world.advance(lambda s: False, 1.0)
    det = state(world, sig)
    assert det.object_state == HELD_BY_BOTH and not det.displaced


def test_losing_the_asteroid_past_the_grace_period_fails_the_task(world):
    begin(world, Lapse())
    sig = world.advance(lambda s: s.task.failed, 3.0)
    assert sig.task.failed and not sig.task.tracking
    assert sig.task.lost_for_s > P.track_grace_seconds


def test_unknown_action_is_refused_with_the_allowed_ones(world):
    with pytest.raises(ValueError, match="allowed: wait, go_to_human"):
        world.start("throw")


def _run(seed: int) -> list[tuple]:
    from colearn_cli.core.humans import make_profile_human

    w = pw.make_pybullet_world(P, make_profile_human("explorer"), seed)
    try:
        out = []
        for _ in range(2):
            w.reset()
            w.advance(lambda s: s.task.stage == RUNNING, 30.0)
            for a in ("go_to_human", "serve", "open_partial"):
                w.start(a)
                s = w.advance(lambda s: s.motion_done, 6.0)
                out.append(
                    (s.t, s.hand_position, s.palm_normal, s.ee_displacement_m, s.object_contacts)
                )
            s = w.advance(lambda s: False, 2.0)
            out.append(
                (s.t, s.hand_position, s.palm_normal, s.ee_displacement_m, s.object_contacts)
            )
            w.end_episode(-10.0)
        return out
    finally:
        w.close()


def test_the_same_seed_gives_the_same_physics():
    assert _run(3) == _run(3)


def test_state_dict_round_trips_the_random_streams(world):
    world.human = Absent()
    state_ = world.state_dict()
    a = world.rng.random()
    world.load_state_dict(state_)
    assert world.rng.random() == a


def test_importing_the_world_module_does_not_import_pybullet():
    import subprocess
    import sys

    code = (
        "import sys, colearn_cli.worlds.pybullet, colearn_cli.worlds.snapshot, colearn_cli.cli.snapshot; "
        "sys.exit(1 if 'pybullet' in sys.modules else 0)"
    )
    assert subprocess.run([sys.executable, "-c", code]).returncode == 0


def test_an_advance_always_makes_progress_even_for_less_than_a_tick(world):
    begin(world, Absent())
    t = world.now()
    sig = world.advance(lambda s: False, 0.001)
    assert sig.t > t
    assert world.advance(lambda s: False, 0.0).t == sig.t
    sig2 = world.advance(lambda s: False, 2.0)
    assert sig2.t - sig.t == pytest.approx(2.0, abs=1e-9)


def test_a_window_without_a_display_is_one_clear_error(monkeypatch):
    from colearn_cli.errors import UsageError

    monkeypatch.delenv("DISPLAY", raising=False)
    monkeypatch.delenv("WAYLAND_DISPLAY", raising=False)
    monkeypatch.setattr("sys.platform", "linux")
    with pytest.raises(UsageError, match="--gui: no display"):
        pw.make_pybullet_world(P, Absent(), 0, gui=True)


class Clumsy(Catcher):
    catch_skill = 0.0  # the palm is never quite beneath the object


def test_a_clumsy_catcher_misses_the_dropped_object(world):
    begin(world, Clumsy())
    act(world, "go_to_human")
    act(world, "drop")
    world.start("open_full")
    sig = world.advance(lambda s: state(world, s).object_state in (HELD_BY_HUMAN, ON_FLOOR), 4.0)
    assert state(world, sig).object_state == ON_FLOOR
    assert state(world, sig).hand_in_ws and state(world, sig).palm_up
