"""Simulated participants: the HumanModel contract and the learning human profiles."""

from __future__ import annotations

from abc import ABC, abstractmethod
from dataclasses import dataclass
from typing import Any, Final

import numpy as np

# Where the robot hand is, as a person at the table sees it.
HOME: Final = "home"
MOVING: Final = "moving"
AT_HUMAN: Final = "at_human"


@dataclass(frozen=True, slots=True)
class Perception:
    """What a person at the table sees and feels at one instant."""

    t: float  # seconds since the episode clock started (negative in the button stage)
    time_left: float  # seconds left on the episode clock
    robot_location: str  # home | moving | at_human
    robot_orientation: str | None  # None, "drop" (robot palm down) or "serve" (palm up)
    closure: float  # how closed the robot hand is: 1 closed .. 0 open
    object_state: str  # one of core.signals' object states
    object_falling: bool
    hand_in_ws: bool  # the human's own hand, as the human knows it
    palm_up: bool
    grasping: bool
    pulling: bool
    task_stage: str  # button | running | done


@dataclass(frozen=True, slots=True)
class Intent:
    """What the human means to do now; the world turns it into motion over time."""

    hand_in_ws: bool = False
    palm_up: bool = True
    grasp: bool = False
    pull: bool = False
    tracking: bool = True  # keeps tracking the asteroid with the other hand
    hold_button: bool = True  # keeps the button pressed (button stage only)
    #: ask me again after this many seconds even if nothing changes (None: only on change)
    reconsider_after: float | None = None


class HumanModel(ABC):
    """A simulated participant who learns from the shared score.

    A live participant is not a HumanModel: in a live study the world senses the real
    person. Worlds call `act` whenever the perception changes (after the model's reaction
    time) and when `reconsider_after` has passed.
    """

    #: the profile's name, as `colearn simulate --profile` takes it
    name: str = "human"
    #: one line for `colearn simulate --list-profiles`
    description: str = ""

    @abstractmethod
    def begin_episode(self, rng: np.random.Generator) -> None:
        """A new episode: choose this episode's strategy and hand pose (may use `rng`)."""

    @abstractmethod
    def act(self, perception: Perception, t: float) -> Intent:
        """The intent given what the human perceives at episode time `t`."""

    @abstractmethod
    def end_episode(self, score: float) -> None:
        """Learn from the shared score of the episode just ended (+10..+30 or -10)."""

    def reaction_time(self, rng: np.random.Generator) -> float:
        """Seconds between a change the human perceives and the human's response."""
        return 0.3

    @property
    def strategy(self) -> str | None:
        """The strategy the human is trying in this episode (for logs), if it has one."""
        return None

    def state_dict(self) -> dict[str, Any]:
        """What the model has learned, as plain data, so that a resumed study continues."""
        return {}

    def load_state_dict(self, state: dict[str, Any]) -> None:
        return None


# ---------------------------------------------------------------------------------------
# The built-in profiles: learning humans that resemble the thesis' six teams in kind.
# ---------------------------------------------------------------------------------------

CATCH = "catch"  # hand under the object, palm up, waits to be given it (pairs with S1)
PULL = "pull"  # grasps and pulls until the robot lets go (pairs with S2)
TAKE = "take"  # waits for a half-open hand and takes the object out (pairs with S3)
STRATEGIES = (CATCH, PULL, TAKE)


@dataclass(frozen=True)
class Profile:
    """How one kind of participant behaves and learns. Times in seconds."""

    name: str
    description: str
    strategies: tuple[str, ...] = STRATEGIES
    prior: tuple[tuple[str, float], ...] = ()  # initial value of (strategy/palm) arms
    learning_rate: float = 0.2  # value += lr * (score - value)
    temperature: float = 3.0  # softmax over arm values, in score points
    min_temperature: float = 1.0
    temperature_decay: float = 0.97  # per episode: the person settles
    reaction_mean: float = 0.35
    reaction_sd: float = 0.1
    enter_delay: tuple[float, float] = (0.3, 1.5)  # hand into the workspace after the start
    lapse_rate: float = 0.03  # chance per episode of losing the asteroid
    lapse_decay: float = 1.0  # lapse_rate multiplies by this each episode (practice)
    lapse_s: tuple[float, float] = (0.5, 2.5)
    catch_skill: float = 0.9  # chance of catching a dropped object with the palm beneath it
    patience_s: float | None = 5.0  # at the human, still closed this long: pull (None: never)
    switch_after: int | None = None  # episodes before the switcher turns to pulling
    never_grasps_uninvited: bool = False  # takes the object only once the robot released it
    fidget: float = 0.0  # chance per consultation of turning the palm for no reason


def _arms(strategies: tuple[str, ...]) -> tuple[tuple[str, bool], ...]:
    return tuple((s, up) for s in strategies for up in (True, False))


def _arm_name(arm: tuple[str, bool]) -> str:
    return f"{arm[0]}/{'up' if arm[1] else 'down'}"


PROFILES: dict[str, Profile] = {
    p.name: p
    for p in (
        Profile(
            "trainer",
            "wants to train the robot to let go: holds a palm up and waits; never takes without permission",
            strategies=(CATCH,),
            prior=(("catch/up", 12.0), ("catch/down", 4.0)),
            learning_rate=0.25,
            temperature=2.0,
            patience_s=None,
            never_grasps_uninvited=True,
        ),
        Profile(
            "puller",
            "prefers pulling: grasps the object and pulls until the robot lets go",
            prior=(("pull/down", 14.0), ("pull/up", 10.0), ("catch/up", 4.0), ("take/down", 6.0)),
            learning_rate=0.2,
            temperature=2.5,
            patience_s=2.0,
        ),
        Profile(
            "taker",
            "takes the object from a half-open hand; pulls only when the robot keeps it closed long",
            prior=(("take/down", 14.0), ("take/up", 10.0), ("catch/up", 6.0), ("pull/down", 4.0)),
            learning_rate=0.2,
            temperature=2.5,
            patience_s=6.0,
        ),
        Profile(
            "overloaded",
            "often loses the asteroid (the secondary task), reacts late and learns slowly",
            prior=(("catch/up", 8.0), ("pull/down", 8.0), ("take/down", 8.0)),
            learning_rate=0.05,
            temperature=4.0,
            min_temperature=2.0,
            temperature_decay=0.995,
            reaction_mean=0.7,
            reaction_sd=0.25,
            enter_delay=(0.8, 4.0),
            lapse_rate=0.45,
            lapse_decay=0.99,
            catch_skill=0.7,
        ),
        Profile(
            "switcher",
            "learns fast, then fails on purpose (lets released objects fall) to train the robot to wait for a pull",
            prior=(("catch/up", 12.0), ("take/down", 8.0), ("pull/down", 6.0)),
            learning_rate=0.5,
            temperature=1.5,
            min_temperature=0.5,
            temperature_decay=0.9,
            switch_after=30,
            patience_s=3.0,
        ),
        Profile(
            "explorer",
            "never settles: keeps trying other strategies and palm orientations",
            learning_rate=0.1,
            temperature=25.0,
            min_temperature=25.0,
            temperature_decay=1.0,
            fidget=0.15,
            patience_s=4.0,
        ),
    )
}


class LearningHuman(HumanModel):
    """A participant who picks a strategy and a palm orientation per episode (softmax over
    learned values of the shared score) and plays it out with reaction delays."""

    def __init__(self, profile: Profile) -> None:
        self.profile = profile
        self.name = profile.name
        self.description = profile.description
        self.arms = _arms(profile.strategies)
        prior = dict(profile.prior)
        self.values = np.array([prior.get(_arm_name(a), 0.0) for a in self.arms], dtype=float)
        self.temperature = profile.temperature
        self.lapse_rate = profile.lapse_rate
        self.episodes = 0
        self._arm = 0
        self._rng: np.random.Generator | None = None
        self._enter_at = 0.0
        self._lapse: tuple[float, float] | None = None
        self._closed_since: float | None = None
        self._palm_up = True
        self._withdrawn = False

    @property
    def strategy(self) -> str | None:
        s, up = self.arms[self._arm]
        if self.switching:
            return "pull (training)"
        return s

    @property
    def switching(self) -> bool:
        return self.profile.switch_after is not None and self.episodes >= self.profile.switch_after

    @property
    def catch_skill(self) -> float:
        return self.profile.catch_skill

    def begin_episode(self, rng: np.random.Generator) -> None:
        p = self.profile
        self._rng = rng
        if self.switching:
            self._arm = self.arms.index((PULL, False)) if (PULL, False) in self.arms else 0
        else:
            z = (self.values - self.values.max()) / max(self.temperature, 1e-9)
            w = np.exp(z)
            self._arm = int(rng.choice(len(self.arms), p=w / w.sum()))
        self._palm_up = self.arms[self._arm][1]
        self._enter_at = float(rng.uniform(*p.enter_delay))
        self._lapse = None
        if rng.random() < self.lapse_rate:
            start = float(rng.uniform(0.0, 4.0))
            self._lapse = (start, start + float(rng.uniform(*p.lapse_s)))
        self._closed_since = None
        self._withdrawn = False

    def reaction_time(self, rng: np.random.Generator) -> float:
        p = self.profile
        return max(0.08, float(rng.normal(p.reaction_mean, p.reaction_sd)))

    def act(self, perception: Perception, t: float) -> Intent:
        p = self.profile
        if perception.task_stage != "running":
            return Intent(hand_in_ws=False, palm_up=self._palm_up, hold_button=True)
        strategy, _ = self.arms[self._arm]
        wake: list[float] = []
        tracking = True
        if self._lapse is not None:
            a, b = self._lapse
            if t < a:
                wake.append(a - t)
            elif t < b:
                tracking = False
                wake.append(b - t)
        if self._rng is not None and p.fidget and self._rng.random() < p.fidget:
            self._palm_up = not self._palm_up
        in_ws = t >= self._enter_at
        if not in_ws:
            wake.append(self._enter_at - t)
        at_human = perception.robot_location == AT_HUMAN
        released = perception.object_state == "resting" or perception.object_falling
        closed = perception.closure > 0.95
        if at_human and closed and perception.object_state in ("held_by_robot", "held_by_both"):
            if self._closed_since is None:
                self._closed_since = t
        else:
            self._closed_since = None
        impatient = (
            p.patience_s is not None
            and self._closed_since is not None
            and t - self._closed_since >= p.patience_s
        )
        if p.patience_s is not None and self._closed_since is not None and not impatient:
            wake.append(self._closed_since + p.patience_s - t)
        grasp = pull = False
        palm_up = self._palm_up
        if self.switching:
            # training the robot: only a pull may end in a handover; a release is let fall
            if released and not perception.grasping:
                self._withdrawn = True
            if self._withdrawn:
                in_ws = False
            elif at_human and in_ws:
                grasp = pull = True
        elif strategy == CATCH:
            palm_up = self._palm_up
            if released and perception.object_state == "resting":
                grasp = True  # the robot let go on its open palm: permission to take it
            elif impatient and not p.never_grasps_uninvited:
                grasp = pull = True
        elif strategy == PULL:
            if at_human and in_ws:
                grasp = pull = True
        elif strategy == TAKE:
            if at_human and in_ws and (not closed or impatient):
                grasp = pull = True
            elif released and perception.object_state == "resting":
                grasp = True
        return Intent(
            hand_in_ws=in_ws,
            palm_up=palm_up,
            grasp=grasp,
            pull=pull,
            tracking=tracking,
            hold_button=False,
            reconsider_after=min(wake) if wake else None,
        )

    def end_episode(self, score: float) -> None:
        p = self.profile
        lr = p.learning_rate
        self.values[self._arm] += lr * (score - self.values[self._arm])
        self.temperature = max(p.min_temperature, self.temperature * p.temperature_decay)
        self.lapse_rate *= p.lapse_decay
        self.episodes += 1

    def state_dict(self) -> dict[str, Any]:
        return {
            "profile": self.profile.name,
            "values": self.values.tolist(),
            "temperature": self.temperature,
            "lapse_rate": self.lapse_rate,
            "episodes": self.episodes,
        }

    def load_state_dict(self, state: dict[str, Any]) -> None:
        self.values = np.array(state["values"], dtype=float)
        self.temperature = float(state["temperature"])
        self.lapse_rate = float(state["lapse_rate"])
        self.episodes = int(state["episodes"])


def make_profile_human(name: str) -> LearningHuman:
    try:
        return LearningHuman(PROFILES[name])
    except KeyError:
        raise ValueError(
            f"unknown human profile {name!r}; allowed: {', '.join(PROFILES)}"
        ) from None
