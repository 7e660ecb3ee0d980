"""The event-level world on its own: plausible timings and the shared physical semantics."""

from __future__ import annotations

import numpy as np
import pytest

from colearn_cli.core.protocol import load_protocol
from colearn_cli.core.signals import HUMAN_HAND, ROBOT_HAND, DetectRules, detect
from colearn_cli.worlds.events import EventWorld
from tests.worlds.scripted import Absent, Catcher, Puller

P = load_protocol("thesis")
RULES = DetectRules.from_protocol(P)


def world(human, seed=0):
    return EventWorld(P, human, np.random.default_rng(seed), np.random.default_rng(seed + 1))


def to_running(w):
    w.reset()
    return w.advance(lambda s: s.task.stage == "running", 1e6)


def finish(w, action):
    w.start(action)
    return w.advance(lambda s: s.motion_done, 10.0)


def test_reset_puts_the_object_in_the_closed_robot_hand_and_the_button_stage_first():
    w = world(Catcher())
    sig = w.reset()
    assert sig.closure == 1.0 and sig.object_contacts == frozenset({ROBOT_HAND})
    assert sig.task.stage == "button"
    t0 = sig.t
    sig = w.advance(lambda s: s.task.stage == "running", 1e6)
    # the robot returns home, the human presses after a reaction, holds for hold_seconds
    assert sig.t - t0 >= P.reset_seconds + P.hold_seconds
    assert detect(sig, RULES).hand_in_ws is False


def test_motions_take_plausible_sampled_durations():
    durations = []
    for seed in range(20):
        w = world(Catcher(), seed)
        to_running(w)
        t = w.now()
        finish(w, "go_to_human")
        finish(w, "drop")
        durations.append(w.now() - t)
    assert 1.2 < np.mean(durations) < 3.0 and np.std(durations) > 0.05


def test_a_released_object_falls_to_the_floor_without_a_hand_beneath():
    w = world(Absent())
    to_running(w)
    finish(w, "go_to_human")
    finish(w, "drop")
    w.start("open_full")
    sig = w.advance(lambda s: detect(s, RULES).object_state == "on_floor", 5.0)
    assert detect(sig, RULES).object_state == "on_floor"


def test_a_palm_up_hand_beneath_catches_it():
    w = world(Catcher())
    to_running(w)
    w.advance(lambda s: detect(s, RULES).hand_in_ws, 5.0)
    finish(w, "go_to_human")
    finish(w, "drop")
    w.start("open_full")
    sig = w.advance(lambda s: detect(s, RULES).object_state in ("held_by_human", "on_floor"), 5.0)
    assert detect(sig, RULES).object_state == "held_by_human"


def test_a_pull_on_a_closed_hand_displaces_the_end_effector_and_a_partly_open_hand_lets_go():
    w = world(Puller())
    to_running(w)
    finish(w, "go_to_human")
    finish(w, "serve")
    sig = w.advance(lambda s: detect(s, RULES).displaced, 5.0)
    det = detect(sig, RULES)
    assert det.displaced and det.object_state == "held_by_both"
    assert sig.ee_displacement_m > P.displacement_m
    w.start("open_partial")
    sig = w.advance(lambda s: detect(s, RULES).object_state == "held_by_human", 5.0)
    assert HUMAN_HAND in sig.object_contacts and ROBOT_HAND not in sig.object_contacts


def test_a_wait_lasts_the_decision_timeout_when_nothing_changes():
    w = world(Absent())
    sig = to_running(w)
    t = sig.t
    w.start("wait")
    sig = w.advance(lambda s: False, P.decision_timeout_s)
    assert sig.t == pytest.approx(t + P.decision_timeout_s)
