"""The built-in simulated participants: six learning humans, one for each team of the thesis.

Each profile is a `Profile` (data) played by `LearningHuman`: per episode the person picks a
strategy and a palm orientation by a softmax over values learned from the shared score, and
plays it out with reaction delays and with the mistakes people make. Every mistake is a
chance per episode (or per press, per handover) that falls with practice. Which thesis team a
profile stands for, and what that team did, is written down as checkable expectations in
protocols/profiles/thesis_teams.toml (`colearn profiles check`).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np

from colearn_cli.core import draws
from colearn_cli.core.human_model import AT_HUMAN, HumanModel, Intent, Perception
from colearn_cli.core.records import mypyc_attr

CATCH = "catch"  # hand under the object, palm up, waits to be given it (pairs with S1)
PULL = "pull"  # grasps and pulls until the robot lets go (pairs with S2)
TAKE = "take"  # waits for a half-open hand and takes the object out (pairs with S3)
STRATEGIES = (CATCH, PULL, TAKE)


@dataclass(frozen=True)
class Profile:
    """How one kind of participant behaves, errs and learns. Times in seconds, chances 0..1."""

    name: str
    description: str
    team: str = ""  # the thesis team this profile stands for (A..F)
    strategies: tuple[str, ...] = STRATEGIES
    palms: tuple[bool, ...] = (True, False)  # the palm orientations the person uses (True: up)
    prior: tuple[tuple[str, float], ...] = ()  # initial value of (strategy/palm) arms
    learning_rate: float = 0.2  # value += lr * (score - value)
    temperature: float = 3.0  # softmax over arm values, in score points
    min_temperature: float = 1.0
    temperature_decay: float = 0.97  # per episode: the person settles
    reaction_mean: float = 0.35
    reaction_sd: float = 0.1
    enter_delay: tuple[float, float] = (0.3, 1.5)  # hand into the workspace after the start
    catch_skill: float = 0.9  # chance of catching a dropped object with the palm beneath it
    patience_s: float | None = 5.0  # at the human, still closed this long: pull (None: never)
    never_grasps_uninvited: bool = False  # takes the object only once the robot released it
    fidget: float = 0.0  # chance per consultation of turning the palm for no reason
    #: pulling or taking, the person also picks the object up from the robot's open palm; False:
    #: feels for the object only where the robot holds it (thesis V-E: B, D and F rely on touch)
    takes_from_open_palm: bool = True
    #: pulling, the person pulls only a closed hand (a pull asks the robot to let go)
    pulls_closed_only: bool = False
    # -- mistakes: each chance multiplies by `practice` after every episode -----------------
    #: the asteroid takes the eyes off the handover: the tracking hand stops for lapse_s
    lapse_rate: float = 0.03
    lapse_s: tuple[float, float] = (0.5, 2.5)
    #: absorbed in the game, the person never brings the hand this episode (a timeout)
    absent: float = 0.0
    #: the person comes late, after the robot has set off: the hand enters after late_s
    late: float = 0.0
    late_s: tuple[float, float] = (4.0, 12.0)
    #: the button comes up before the bar is full: it empties, the person presses again
    early_release: float = 0.0
    #: the object the person just received slips from the fingers and falls
    fumble: float = 0.0
    #: a pull too early or too hard: the object comes free before the grasp is secure
    yank: float = 0.0
    #: per episode, every mistake's chance multiplies by this (1: the person does not improve)
    practice: float = 0.97
    # -- changes of mind (thesis V: teams A, B, D and F changed their play late) -------------
    #: until this episode a palm held down turns up when the robot comes to drop (the person
    #: adapts to the robot); from then on it stays down, to train the robot to serve instead
    adapts_palm_until: int | None = None
    #: until `adapts_palm_until`, the chance per episode that the person leaves an object served
    #: on the robot's open palm lying there: they train the robot to drop, their way (thesis
    #: V-C: participant A's main goal was to train the robot to follow their preferred strategy)
    leaves_served: float = 0.0
    #: from `adapts_palm_until` on, the chance per episode that the person holds the palm down
    #: whatever it learned, to train the robot to serve it (thesis V-D: team A's robot turned
    #: to serving the palm held down just after the start of the third set)
    keeps_palm_down: float = 0.0
    #: from this episode on the person prefers `prefer` (a new idea of what works best)
    prefer_after: int | None = None
    prefer: str | None = None
    #: episodes before the person fails on purpose to train the robot to wait for a pull
    switch_after: int | None = None


def _arms(strategies: tuple[str, ...], palms: tuple[bool, ...]) -> tuple[tuple[str, bool], ...]:
    return tuple((s, up) for s in strategies for up in palms)


def _arm_name(arm: tuple[str, bool]) -> str:
    return f"{arm[0]}/{'up' if arm[1] else 'down'}"


# subclassed from source (a variant of a profile, as tests build one): the compiled build lets it
@mypyc_attr(allow_interpreted_subclasses=True)
class LearningHuman(HumanModel):
    """A participant who picks a strategy and a palm orientation per episode (softmax over
    learned values of the shared score) and plays it out with reaction delays and mistakes."""

    def __init__(self, profile: Profile) -> None:
        self.profile = profile
        self.name = profile.name
        self.description = profile.description
        self.arms = _arms(profile.strategies, profile.palms)
        prior = dict(profile.prior)
        self.values = np.array([prior.get(_arm_name(a), 0.0) for a in self.arms], dtype=float)
        self.temperature = profile.temperature
        self.lapse_rate = profile.lapse_rate
        self.episodes = 0  # also works out what follows from it (the setter)
        self._arm = 0
        self._rng: np.random.Generator | None = None
        self._enter_at = 0.0
        self._lapse: tuple[float, float] | None = None
        self._closed_since: float | None = None
        self._palm_up = True
        self._withdrawn = False
        self._preferring = False
        self._leaves_served = False

    @property
    def strategy(self) -> str | None:
        if self.switching:
            return "pull (training)"
        return self.arms[self._arm][0]

    @property
    def switching(self) -> bool:
        return self.profile.switch_after is not None and self.episodes >= self.profile.switch_after

    @property
    def episodes(self) -> int:
        """Episodes the person has learned from."""
        return self._episodes

    @episodes.setter
    def episodes(self, n: int) -> None:
        # what follows from the count is worked out once per change of it, not at every
        # consultation: whether the person is switching, and practice**episodes for `chance`
        self._episodes = n
        self._switching = self.switching
        self._practised = self.profile.practice**n
        # before adapts_palm_until the person adapts to the robot, from it on teaches a serve
        until = self.profile.adapts_palm_until
        self._adapting = until is not None and n < until
        self._teaching_serve = until is not None and n >= until and self.profile.keeps_palm_down > 0

    def _among(self, rng: np.random.Generator, mine: list[int]) -> int:
        """One of the arms `mine` (their indices), by the softmax over their values."""
        values = [float(self.values[i]) for i in mine]
        return mine[draws.softmax_choice(rng, values, max(self.temperature, 1e-9))]

    @property
    def catch_skill(self) -> float:
        return self.profile.catch_skill

    def chance(self, first: float) -> float:
        """A mistake's chance now: its first-episode chance, lowered by practice."""
        return first * self._practised

    def begin_episode(self, rng: np.random.Generator) -> None:
        p = self.profile
        self._rng = rng
        if p.prefer_after is not None and self.episodes >= p.prefer_after and not self._preferring:
            self._preferring = True
            best = float(self.values.max())
            for i, (s, _) in enumerate(self.arms):
                if s == p.prefer:
                    self.values[i] = max(self.values[i], best + 6.0)
        if self._switching:
            self._arm = self.arms.index((PULL, False)) if (PULL, False) in self.arms else 0
        elif self._preferring:
            # a change of mind holds: the person plays the strategy they came to prefer (one
            # failure in set 4 no longer sends them back; before, one in three takers went
            # back to taking within two episodes), the palm chosen as before among its arms
            self._arm = self._among(rng, [i for i, (s, _) in enumerate(self.arms) if s == p.prefer])
        elif self._teaching_serve and rng.random() < p.keeps_palm_down:
            # teaching the robot to serve: the palm held down, the arm chosen among those
            self._arm = self._among(rng, [i for i, (_, up) in enumerate(self.arms) if not up])
        else:
            self._arm = draws.softmax_choice(rng, self.values.tolist(), max(self.temperature, 1e-9))
        self._palm_up = self.arms[self._arm][1]
        self._leaves_served = bool(
            p.leaves_served and self._adapting and rng.random() < p.leaves_served
        )
        self._enter_at = draws.uniform(rng, *p.enter_delay)
        self._lapse = None
        if rng.random() < self.lapse_rate:
            start = draws.uniform(rng, 0.0, 4.0)
            self._lapse = (start, start + draws.uniform(rng, *p.lapse_s))
        if p.absent and rng.random() < self.chance(p.absent):
            self._enter_at = math.inf
        elif p.late and rng.random() < self.chance(p.late):
            self._enter_at = draws.uniform(rng, *p.late_s)
        self._closed_since = None
        self._withdrawn = False

    def reaction_time(self, rng: np.random.Generator) -> float:
        p = self.profile  # draws.normal(rng, mean, sd), inline: the world asks at every change
        return max(0.08, p.reaction_mean + p.reaction_sd * rng.standard_normal())

    def hold_attempt(self, rng: np.random.Generator, hold_seconds: float) -> float:
        p = self.profile
        if p.early_release and rng.random() < self.chance(p.early_release):
            return draws.uniform(rng, 0.2, 0.8) * hold_seconds
        return hold_seconds + self.reaction_time(rng)

    def holds_on(self, rng: np.random.Generator, released: bool, pulling: bool) -> bool:
        p = self.profile
        if self._switching:  # training the robot to wait for the pull: nothing else is accepted
            return released and pulling
        fail = self.chance(p.fumble) + (self.chance(p.yank) if pulling else 0.0)
        return not (fail and rng.random() < fail)

    def catches(self, rng: np.random.Generator, let_go: bool) -> bool:
        if self.profile.never_grasps_uninvited and not let_go:
            return False  # no success unless the robot lets go (thesis V-C, team A): let fall
        return float(rng.random()) < self.profile.catch_skill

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
        if not in_ws and math.isfinite(self._enter_at):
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
        held = perception.object_state in ("held_by_robot", "held_by_both")
        reachable = held or perception.grasping or p.takes_from_open_palm
        if self._switching:
            # training the robot: only a pull may end in a handover; a release is let fall
            if released and not perception.grasping:
                self._withdrawn = True
            if self._withdrawn:
                in_ws = False
            elif at_human and in_ws:
                grasp = pull = True
        elif strategy == CATCH:
            adapting = self._adapting
            if adapting and perception.robot_orientation == "drop":
                palm_up = True  # the robot comes to drop: the person holds a palm beneath it
            # a hand held half-open is no permission: the palm turns away (one on its way open,
            # as open_full's in a world whose closure moves, is the robot letting go)
            half_open = 0.0 < perception.closure <= 0.95 and not perception.hand_moving
            if p.never_grasps_uninvited and half_open:
                palm_up = False
            if released and perception.object_state == "resting":
                # the robot let go on its open palm: permission to take it (unless the person
                # is teaching the robot to drop, and leaves it lying)
                grasp = not self._leaves_served
            elif impatient and not p.never_grasps_uninvited:
                grasp = pull = True
        elif strategy == PULL:
            # having come to prefer pulling, the person pulls only a closed hand: a half-open
            # one is not the robot waiting for the pull
            # (and one who never takes uninvited does not draw it from a half-open hand)
            picky = self._preferring or p.never_grasps_uninvited or p.pulls_closed_only
            # a pull under way goes on while the hand opens under it: the robot letting go
            # (it stopped: a hand opening under the pull was let go of, the object dropped)
            pulling_on = perception.grasping and perception.pulling
            if at_human and in_ws and (closed or not picky or pulling_on) and reachable:
                grasp = pull = True
        elif strategy == TAKE:
            # having come to prefer taking, the person no longer pulls when kept waiting
            patient = self._preferring and p.prefer == TAKE
            if at_human and in_ws and (not closed or (impatient and not patient)) and reachable:
                grasp = pull = True
            elif released and perception.object_state == "resting" and p.takes_from_open_palm:
                grasp = True
        return Intent(
            in_ws,  # hand_in_ws
            palm_up,  # palm_up
            grasp,  # grasp
            pull,  # pull
            tracking,  # tracking
            False,  # hold_button
            min(wake) if wake else None,  # reconsider_after
        )

    def end_episode(self, score: float) -> None:
        p = self.profile
        lr = p.learning_rate
        self.values[self._arm] += lr * (score - self.values[self._arm])
        self.temperature = max(p.min_temperature, self.temperature * p.temperature_decay)
        self.lapse_rate *= p.practice
        self.episodes += 1

    def state_dict(self) -> dict[str, Any]:
        return {
            "profile": self.profile.name,
            "values": self.values.tolist(),
            "temperature": self.temperature,
            "lapse_rate": self.lapse_rate,
            "episodes": self.episodes,
            "preferring": self._preferring,
        }

    def load_state_dict(self, state: dict[str, Any]) -> None:
        self.values = np.array(state["values"], dtype=float)
        self.temperature = float(state["temperature"])
        self.lapse_rate = float(state["lapse_rate"])
        self.episodes = int(state["episodes"])
        self._preferring = bool(state.get("preferring", False))
