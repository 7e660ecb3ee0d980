"""Scripted participants and a scripted robot policy, for contract tests on every world.

Each scripted human plays one strategy with no learning and no randomness, so that what a
test asserts follows from the method alone.
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np

from colearn_cli.core.agent import Choice, Hyper, PhaseQLearner
from colearn_cli.core.humans import AT_HUMAN, HumanModel, Intent, Perception


class ScriptedHuman(HumanModel):
    name = "scripted"
    catch_skill = 1.0

    def __init__(self, enter: bool = True, palm_up: bool = True) -> None:
        self.enter = enter
        self.palm_up = palm_up
        self.scores: list[float] = []

    def begin_episode(self, rng: np.random.Generator) -> None:
        return None

    def reaction_time(self, rng: np.random.Generator) -> float:
        return 0.2

    def end_episode(self, score: float) -> None:
        self.scores.append(score)

    def running(self, p: Perception) -> bool:
        return p.task_stage == "running"

    def act(self, perception: Perception, t: float) -> Intent:
        if not self.running(perception):
            return Intent(hand_in_ws=False, palm_up=self.palm_up, hold_button=True)
        return Intent(hand_in_ws=self.enter, palm_up=self.palm_up, hold_button=False)


class Catcher(ScriptedHuman):
    """Holds a palm up in the workspace and waits for the object to be dropped into it."""

    name = "catcher"


class Absent(ScriptedHuman):
    """Never puts a hand into the workspace."""

    name = "absent"

    def __init__(self) -> None:
        super().__init__(enter=False)


class Puller(ScriptedHuman):
    """Grasps the object as soon as the robot is there and pulls until it is free."""

    name = "puller"

    def __init__(self) -> None:
        super().__init__(palm_up=False)

    def act(self, perception: Perception, t: float) -> Intent:
        if not self.running(perception):
            return super().act(perception, t)
        there = perception.robot_location == AT_HUMAN and perception.hand_in_ws
        return Intent(hand_in_ws=True, palm_up=False, grasp=there, pull=there, hold_button=False)


class Taker(ScriptedHuman):
    """Grasps and takes the object only once the robot hand is partly open."""

    name = "taker"

    def __init__(self) -> None:
        super().__init__(palm_up=False)

    def act(self, perception: Perception, t: float) -> Intent:
        if not self.running(perception):
            return super().act(perception, t)
        there = perception.robot_location == AT_HUMAN and perception.hand_in_ws
        take = there and perception.closure <= 0.95
        return Intent(hand_in_ws=True, palm_up=False, grasp=take, pull=take, hold_button=False)


class LateEntry(ScriptedHuman):
    """Enters the workspace after `delay` seconds of the episode clock (to end a wait)."""

    name = "late"

    def __init__(self, delay: float = 1.0) -> None:
        super().__init__()
        self.delay = delay

    def act(self, perception: Perception, t: float) -> Intent:
        if not self.running(perception):
            return super().act(perception, t)
        inside = t >= self.delay
        return Intent(
            hand_in_ws=inside,
            palm_up=True,
            hold_button=False,
            reconsider_after=None if inside else self.delay - t,
        )


Policy = Callable[[str, str], str]


class ScriptedRobot(PhaseQLearner):
    """A real phase learner (it learns, it is stored) whose choices follow a script."""

    def __init__(self, policy: Policy, hyper: Hyper | None = None) -> None:
        super().__init__(hyper or Hyper(), np.random.default_rng(0))
        self.policy = policy
        self.seen: list[tuple[str, str, str]] = []

    def choose(self, phase: str, state: str) -> Choice:
        action = self.policy(phase, state)
        self.seen.append((phase, state, action))
        return Choice(action, False, self.epsilon)


def policy(
    start: str = "go_to_human",
    approach: str = "drop",
    transfer: str = "open_full",
    transfer_after: dict[str, str] | None = None,
) -> Policy:
    """go_to_human, then an orientation, then `transfer` (or per-state actions in phase 3)."""

    def choose(phase: str, state: str) -> str:
        if phase == "start":
            return start
        if phase == "approach":
            return approach
        if transfer_after and state in transfer_after:
            return transfer_after[state]
        return transfer

    return choose
