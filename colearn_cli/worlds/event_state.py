"""The event-level world's state and its event queue (worlds/events.py builds on these).

`EventState` holds where the robot, the object and the human's hand are, and a heap of timed
events; a newer event of the same key makes an older one stale. Durations are sampled from the
world's random stream, reactions from the human's, so a seed gives the same events.
"""

from __future__ import annotations

import heapq
import math
from dataclasses import dataclass
from heapq import heappush
from typing import Any

import numpy as np

from colearn_cli.core import draws
from colearn_cli.core.humans import HOME, HumanModel, Intent
from colearn_cli.core.protocol import Protocol
from colearn_cli.core.records import mypyc_attr
from colearn_cli.core.signals import (
    BUTTON,
    FLOOR,
    HUMAN_HAND,
    ROBOT_HAND,
    Signals,
    TaskStatus,
)

#: the human's intent before the first consultation of an episode (an Intent is immutable)
_AT_RESET = Intent(hand_in_ws=False, hold_button=True)

# where the object is
IN_ROBOT = "robot"
BOTH = "both"
WITH_HUMAN = "human"
FALLING = "falling"
RESTING = "resting"
ON_FLOOR = "floor"

_CONTACTS = {
    IN_ROBOT: frozenset({ROBOT_HAND}),
    BOTH: frozenset({ROBOT_HAND, HUMAN_HAND}),
    WITH_HUMAN: frozenset({HUMAN_HAND}),
    FALLING: frozenset(),
    RESTING: frozenset({ROBOT_HAND}),
    ON_FLOOR: frozenset({FLOOR}),
}
_OBJECT_STATE = {
    IN_ROBOT: "held_by_robot",
    BOTH: "held_by_both",
    WITH_HUMAN: "held_by_human",
    FALLING: "in_air",
    RESTING: "resting",
    ON_FLOOR: "on_floor",
}
UP = (0.0, 0.0, 1.0)
DOWN = (0.0, 0.0, -1.0)


@dataclass(frozen=True, slots=True)
class Durations:
    """Mean and spread (s) of every timed change; sampled from a normal, clipped at 30 % of the mean."""

    go_to_human: tuple[float, float] = (0.6, 0.1)  # leaves home; the orientation is chosen en route
    orient_and_arrive: tuple[float, float] = (1.4, 0.2)  # drop / serve: reaches the handover pose
    orient_at_home: tuple[float, float] = (0.8, 0.1)  # flat learner: turning without moving
    hand_enter: tuple[float, float] = (0.6, 0.15)
    hand_leave: tuple[float, float] = (0.4, 0.1)
    palm_turn: tuple[float, float] = (0.3, 0.05)
    grasp: tuple[float, float] = (0.25, 0.05)
    pull_build: tuple[float, float] = (0.1, 0.03)  # until the end effector is displaced
    slide_out: tuple[float, float] = (
        0.15,
        0.04,
    )  # pulled out of a partly open hand (as in pybullet)
    fall: float = 0.45  # from the hand to the floor, about 1 m
    catch_fall: float = 0.15  # from the hand into a palm beneath it
    slip_mean: float = 4.0  # a partly open hand, palm down, loses the object after ~this
    roll_off_mean: float = 2.0  # an object left on the open palm (serve) rolls off after ~this


# a base of EventWorld, which tests subclass from source: the compiled build lets them
@mypyc_attr(allow_interpreted_subclasses=True)
class EventState:
    """The world's state and its queue of timed events, in simulated time."""

    def __init__(
        self,
        protocol: Protocol,
        human: HumanModel,
        rng: np.random.Generator,
        human_rng: np.random.Generator,
        durations: Durations | None = None,
    ) -> None:
        self.human = human
        self.rng = rng
        self.human_rng = human_rng
        # what the world's and the human's single draws come from: the generators, or their
        # compiled streams (core/draws.py: stream), the same values
        self._draw: Any = draws.stream(rng)
        self._hdraw: Any = draws.stream(human_rng)
        self.d = durations or Durations()
        self.use_protocol(protocol)
        self.t = 0.0
        self._reset_state()

    def use_protocol(self, protocol: Protocol) -> None:
        """The values the world takes from the protocol (a study's next block may change them)."""
        self.protocol = protocol
        self._episode_s: float = protocol.episode_seconds
        lo, hi = protocol.workspace_lo, protocol.workspace_hi
        self._in_pos = tuple((a + b) / 2 for a, b in zip(lo, hi))
        self._out_pos = (lo[0] - 0.3, hi[1] + 0.3, lo[2])
        self.partial = protocol.partial_closure
        self.displaced_m = protocol.displacement_m + 0.02
        self.speed = protocol.motion_speed  # the robot's motions take 1/speed as long
        # read at every episode: plain attributes, not the protocol's dictionary lookups
        self._reset_s: float = protocol.reset_seconds
        self._hold_s: float = protocol.hold_seconds
        self._grace_s: float = protocol.track_grace_seconds

    # -- resume -----------------------------------------------------------------------
    def state_dict(self) -> dict:
        return {
            "t": self.t,
            "rng": self.rng.bit_generator.state,
            "human_rng": self.human_rng.bit_generator.state,
            "human": self.human.state_dict(),
        }

    def load_state_dict(self, state: dict) -> None:
        self.t = float(state["t"])
        self.rng.bit_generator.state = state["rng"]
        self.human_rng.bit_generator.state = state["human_rng"]
        self.human.load_state_dict(state["human"])

    # -- state ------------------------------------------------------------------------
    def _reset_state(self) -> None:
        self.loc = HOME
        self.orient: str | None = None
        self.heading: str | None = None  # the orientation the robot is turning to
        self.closure = 1.0
        # the robot hand on its way open: (since, from closure, to closure), core/hand.py
        self._opening: tuple[float, float, float] | None = None
        self.motion_done = True
        self.obj = IN_ROBOT
        self.displacement = 0.0
        self.hand_in = False
        self.palm_up = True
        self.grasping = False
        self.pulling = False
        self.intent = _AT_RESET
        self.stage = BUTTON
        self.tracking = True
        self.lost_since: float | None = None
        self.task_failed = False
        self.t0 = math.inf  # episode clock start
        self.catch_ok = False
        self._heap: list[tuple[float, int, str, str, int]] = []
        self._seq = 0
        self._gen: dict[str, int] = {}
        # key -> generation of its last scheduled event while that event is in the heap: makes
        # _pending a lookup instead of a scan of the heap
        self._queued: dict[str, int] = {}
        self._consult_at = math.inf
        self._sig: Signals | None = None
        self._task: TaskStatus | None = None

    def _sample(self, spec: tuple[float, float]) -> float:
        mean, sd = spec
        return max(0.3 * mean, mean + sd * float(self._draw.standard_normal()))

    def _motion(self, spec: tuple[float, float]) -> float:
        """A robot motion's duration at the protocol's motion_speed."""
        return self._sample(spec) / self.speed

    def _schedule(self, dt: float, kind: str, key: str | None = None) -> None:
        """Schedule an event; a newer event of the same key makes the older one stale."""
        if key is None:
            key = kind
        gens = self._gen
        gen = gens[key] = gens.get(key, 0) + 1
        self._queued[key] = gen
        seq = self._seq = self._seq + 1
        heappush(self._heap, (self.t + dt, seq, kind, key, gen))

    def _cancel(self, key: str) -> None:
        # only an event in the heap can be made stale (a key in _queued is in _gen too); one
        # that is stale already stays so
        if key in self._queued:
            self._gen[key] += 1

    def _pending(self, key: str) -> bool:
        """An event of this key is in the heap and neither superseded nor cancelled."""
        gen = self._gen.get(key)
        return gen is not None and self._queued.get(key) == gen

    def _pop(self) -> tuple[float, int, str, str, int]:
        """The next event off the heap (stale or not)."""
        event = heapq.heappop(self._heap)
        key, gen = event[3], event[4]
        if self._queued.get(key) == gen:
            del self._queued[key]
        return event

    def _changed(self) -> None:
        """Something the human can perceive changed: they respond after their reaction time."""
        self._sig = None
        when = self.t + self.human.reaction_time(self._hdraw)
        if when < self._consult_at or self._consult_at <= self.t:
            self._consult_at = when
            self._schedule(when - self.t, "consult")
