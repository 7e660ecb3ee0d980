"""A person who takes the object from a half-open hand and fumbles it is liable for the drop,
in the event world and in PyBullet alike (in PyBullet the half-open fingers it slid along used
to read as the robot holding it again, which made every fumble the robot's)."""

from __future__ import annotations

import numpy as np
import pytest

from colearn_cli.core.episode import run_episode
from colearn_cli.core.protocol import load_protocol
from colearn_cli.core.signals import DetectRules
from tests.worlds.scripted import ScriptedRobot, Taker, policy

P = load_protocol("thesis")
RULES = DetectRules.from_protocol(P)


class Fumbler(Taker):
    """Takes the object out of a half-open hand, then it slips from the fingers."""

    def holds_on(self, rng: np.random.Generator, released: bool, pulling: bool) -> bool:
        return False


@pytest.mark.parametrize(
    "world_name", ["events", pytest.param("pybullet", marks=pytest.mark.physics)]
)
def test_a_fumbled_take_is_a_human_liable_drop(world_name):
    rng, hrng = np.random.default_rng(3), np.random.default_rng(4)
    if world_name == "events":
        from colearn_cli.worlds.events import EventWorld

        world = EventWorld(P, Fumbler(), rng, hrng)
    else:
        pytest.importorskip("pybullet")
        from colearn_cli.worlds.pybullet import make_pybullet_world

        world = make_pybullet_world(P, Fumbler(), rng, human_rng=hrng)
    robot = ScriptedRobot(policy(approach="serve", transfer="open_partial"))
    try:
        results = [run_episode(world, robot, P, RULES) for _ in range(2)]
    finally:
        world.close()
    assert [(r.outcome, r.end_cause, r.liability) for r in results] == [
        ("failure", "dropped", "human")
    ] * 2
