"""The cross-world contract: the same scripted participants and robot policies give the same
outcomes, strategies and liabilities on every simulated world (issue 3, item 5).

The event-level world is the reference semantics; the PyBullet world must reach the same
verdicts through physics, judged by the same `detect()`.
"""

from __future__ import annotations

import numpy as np
import pytest

from colearn_cli.core.episode import run_episode
from colearn_cli.core.humans import HumanModel
from colearn_cli.core.protocol import load_protocol
from colearn_cli.core.signals import DetectRules
from tests.worlds.scripted import Absent, Catcher, LateEntry, Puller, ScriptedRobot, Taker, policy

P = load_protocol("thesis")
RULES = DetectRules.from_protocol(P)
WORLDS = ["events", pytest.param("pybullet", marks=pytest.mark.physics)]


def make_world(name: str, human: HumanModel, seed: int):
    world_rng, human_rng = np.random.default_rng(seed), np.random.default_rng(seed + 1)
    if name == "events":
        from colearn_cli.worlds.events import EventWorld

        return EventWorld(P, human, world_rng, human_rng)
    pytest.importorskip("pybullet")
    from colearn_cli.worlds.pybullet import make_pybullet_world

    return make_pybullet_world(P, human, world_rng, human_rng=human_rng)


def play(world_name: str, human: HumanModel, pol, seed: int = 0):
    world = make_world(world_name, human, seed)
    try:
        return run_episode(world, ScriptedRobot(pol), P, RULES)
    finally:
        world.close()


@pytest.mark.parametrize("world", WORLDS)
def test_catcher_under_a_released_object_succeeds_with_s1(world):
    res = play(world, Catcher(), policy(approach="drop", transfer="open_full"))
    assert res.outcome == "success" and res.strategy == "S1", res.end_cause
    assert res.steps[-1].action == "open_full" and not res.steps[-1].observation.displaced


@pytest.mark.parametrize("world", WORLDS)
def test_puller_succeeds_with_s2_when_the_robot_lets_go_of_the_pull(world):
    res = play(
        world,
        Puller(),
        policy(approach="serve", transfer="wait", transfer_after={"pulled_closed": "open_full"}),
    )
    assert res.outcome == "success" and res.strategy == "S2", res.end_cause
    assert res.steps[-1].state == "pulled_closed" and res.steps[-1].action == "open_full"


@pytest.mark.parametrize("world", WORLDS)
def test_taker_succeeds_with_s3_from_a_half_open_hand(world):
    res = play(
        world,
        Taker(),
        policy(approach="serve", transfer="open_partial", transfer_after={"partly_open": "wait"}),
    )
    assert res.outcome == "success" and res.strategy == "S3", res.end_cause
    assert "open_full" not in [s.action for s in res.steps]


@pytest.mark.parametrize("world", WORLDS)
def test_opening_fully_with_no_hand_beneath_drops_the_object_robot_liable(world):
    res = play(world, Absent(), policy(approach="drop", transfer="open_full"))
    assert res.outcome == "failure" and res.end_cause == "dropped" and res.liability == "robot"
    assert res.score == -10


@pytest.mark.parametrize("world", WORLDS)
def test_a_hand_that_never_enters_times_out_human_liable(world):
    res = play(world, Absent(), policy(start="wait"))
    assert res.outcome == "failure" and res.end_cause == "timeout" and res.liability == "human"
    assert res.duration_s == pytest.approx(P.episode_seconds, abs=0.05)


@pytest.mark.parametrize("world", WORLDS)
def test_a_wait_ends_when_the_observation_changes(world):
    res = play(world, LateEntry(delay=1.0), policy(start="wait"))
    first = res.steps[0]
    assert first.state == "initial" and first.action == "wait"
    assert first.next_state == "in_ws"
    # it ended when the hand arrived, after the human set off at 1 s, before the 2 s timeout
    assert 1.0 < first.t_end < P.decision_timeout_s - 0.05


class Onlooker(Catcher):
    """Holds a hand in the workspace, palm down, and never takes the object (it waits)."""

    name = "onlooker"

    def __init__(self) -> None:
        super().__init__(palm_up=False)


@pytest.mark.parametrize("world", WORLDS)
def test_an_object_left_on_the_open_palm_rolls_off_robot_liable(world):
    # served onto the open palm of a person who does not take it: it lies there, then rolls
    # off (docs/worlds.md); in PyBullet it used to lie there until the clock ran out
    res = play(world, Onlooker(), policy(approach="serve", transfer="open_full"), seed=5)
    assert (res.outcome, res.end_cause, res.liability) == ("failure", "dropped", "robot")
    assert res.duration_s < 0.75 * P.episode_seconds, res.duration_s


@pytest.mark.parametrize("world", WORLDS)
def test_a_half_open_hand_palm_down_loses_the_object_by_itself(world):
    # drop orientation, opened partially, nobody takes it: it slips from the fingers (the
    # event world's slip); in PyBullet a half-open hand used to keep it until the timeout
    res = play(
        world,
        Onlooker(),
        policy(approach="drop", transfer="open_partial", transfer_after={"partly_open": "wait"}),
        seed=5,
    )
    assert (res.outcome, res.end_cause, res.liability) == ("failure", "dropped", "robot")
    assert res.duration_s < 0.75 * P.episode_seconds, res.duration_s


@pytest.mark.parametrize("world", WORLDS)
def test_a_pulled_object_slides_out_once_the_hand_is_partly_open(world):
    # the pull on the closed hand, then open_partial: the object comes free after the opening
    # (the robot sees pulled_partly_open and decides once more), not during it; in PyBullet it
    # used to slide out mid-motion, an S3 in one step where the event world takes two
    res = play(
        world,
        Puller(),
        policy(
            approach="serve",
            transfer="wait",
            transfer_after={"pulled_closed": "open_partial", "pulled_partly_open": "wait"},
        ),
    )
    assert res.outcome == "success" and res.strategy == "S3", res.end_cause
    opening = next(s for s in res.steps if s.action == "open_partial")
    assert opening.state == "pulled_closed" and opening.next_state == "pulled_partly_open"
    assert res.steps[-1].action == "wait"


class Permission(Catcher):
    """Holds a palm up beneath the object but catches only what the robot lets go (team A:
    never takes the object without its permission)."""

    name = "permission"

    def catches(self, rng: np.random.Generator, let_go: bool) -> bool:
        return let_go


@pytest.mark.parametrize("world", WORLDS)
def test_an_object_slipping_from_a_half_open_hand_is_let_fall_by_who_waits_for_permission(world):
    # the human's own `catches` decides, in PyBullet as in the event world (PyBullet used to
    # let geometry catch whatever fell onto the palm, so team A's profile saw S3)
    res = play(
        world,
        Permission(),
        policy(approach="drop", transfer="open_partial", transfer_after={"partly_open": "wait"}),
        seed=5,
    )
    assert (res.outcome, res.end_cause, res.liability) == ("failure", "dropped", "robot")
    res = play(world, Permission(), policy(approach="drop", transfer="open_full"), seed=5)
    assert res.outcome == "success" and res.strategy == "S1", res.end_cause
