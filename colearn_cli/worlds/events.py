"""Event-level handover world: sampled durations, no physics, a discrete-event clock; very fast.

The robot's motions, the human's hand and the object change only at events; between events
nothing happens, so `advance` jumps from one event to the next. The physical semantics are
the ones every world shares (docs/worlds.md): a released object falls in drop orientation
(caught by a palm-up hand beneath it, else it hits the floor), rests on the open palm in serve
orientation, slides out of a partly open hand when pulled, and displaces a closed hand.
"""

from __future__ import annotations

import heapq
import math
from dataclasses import dataclass

import numpy as np

from colearn_cli.core.humans import AT_HUMAN, HOME, MOVING, HumanModel, Intent, Perception
from colearn_cli.core.protocol import Protocol
from colearn_cli.core.signals import (
    BUTTON,
    DONE,
    FLOOR,
    HUMAN_HAND,
    ROBOT_HAND,
    RUNNING,
    Signals,
    TaskStatus,
)
from colearn_cli.core.world import Until, World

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
    open_partial: tuple[float, float] = (0.4, 0.05)
    open_full: tuple[float, float] = (0.5, 0.05)
    hand_enter: tuple[float, float] = (0.6, 0.15)
    hand_leave: tuple[float, float] = (0.4, 0.1)
    palm_turn: tuple[float, float] = (0.3, 0.05)
    grasp: tuple[float, float] = (0.25, 0.05)
    pull_build: tuple[float, float] = (0.25, 0.05)  # until the end effector is displaced
    slide_out: tuple[float, float] = (0.35, 0.08)  # pulled out of a partly open hand
    fall: float = 0.45  # from the hand to the floor, about 1 m
    catch_fall: float = 0.15  # from the hand into a palm beneath it
    slip_mean: float = 4.0  # a partly open hand, palm down, loses the object after ~this
    roll_off_mean: float = 2.0  # an object left on the open palm (serve) rolls off after ~this


class EventWorld(World):
    """The handover as discrete events in simulated time, with a simulated human."""

    name = "events"

    def __init__(
        self,
        protocol: Protocol,
        human: HumanModel,
        rng: np.random.Generator,
        human_rng: np.random.Generator,
        durations: Durations | None = None,
    ) -> None:
        self.protocol = protocol
        self.human = human
        self.rng = rng
        self.human_rng = human_rng
        self.d = durations or Durations()
        lo, hi = protocol.workspace_lo, protocol.workspace_hi
        self._in_pos = tuple((a + b) / 2 for a, b in zip(lo, hi))
        self._out_pos = (lo[0] - 0.3, hi[1] + 0.3, lo[2])
        self.partial = protocol.partial_closure
        self.displaced_m = protocol.displacement_m + 0.02
        self.speed = protocol.motion_speed  # the robot's motions take 1/speed as long
        self.t = 0.0
        self._reset_state()

    # -- state ------------------------------------------------------------------------
    def _reset_state(self) -> None:
        self.loc = HOME
        self.orient: str | None = None
        self.closure = 1.0
        self.motion_done = True
        self.obj = IN_ROBOT
        self.displacement = 0.0
        self.hand_in = False
        self.palm_up = True
        self.grasping = False
        self.pulling = False
        self.intent = Intent(hand_in_ws=False, hold_button=True)
        self.stage = BUTTON
        self.tracking = True
        self.lost_since: float | None = None
        self.task_failed = False
        self.t0 = math.inf  # episode clock start
        self.catch_ok = False
        self._heap: list[tuple[float, int, str, str, int]] = []
        self._seq = 0
        self._gen: dict[str, int] = {}
        self._consult_at = math.inf
        self._sig: Signals | None = None

    def _sample(self, spec: tuple[float, float]) -> float:
        mean, sd = spec
        return max(0.3 * mean, mean + sd * float(self.rng.standard_normal()))

    def _motion(self, spec: tuple[float, float]) -> float:
        """A robot motion's duration at the protocol's motion_speed."""
        return self._sample(spec) / self.speed

    def _schedule(self, dt: float, kind: str, key: str | None = None) -> None:
        """Schedule an event; a newer event of the same key makes the older one stale."""
        key = key or kind
        gen = self._gen.get(key, 0) + 1
        self._gen[key] = gen
        self._seq += 1
        heapq.heappush(self._heap, (self.t + dt, self._seq, kind, key, gen))

    def _cancel(self, key: str) -> None:
        self._gen[key] = self._gen.get(key, 0) + 1

    def _pending(self, key: str) -> bool:
        gen = self._gen.get(key)
        return gen is not None and any(k == key and g == gen for _, _, _, k, g in self._heap)

    def _changed(self) -> None:
        """Something the human can perceive changed: they respond after their reaction time."""
        self._sig = None
        when = self.t + self.human.reaction_time(self.human_rng)
        if when < self._consult_at or self._consult_at <= self.t:
            self._consult_at = when
            self._schedule(when - self.t, "consult")

    # -- the seam -----------------------------------------------------------------------
    def reset(self) -> Signals:
        self._reset_state()
        self.human.begin_episode(self.human_rng)
        # the robot goes back home and takes the object (reset_seconds); then the human presses
        # the button after a reaction
        self._schedule(
            self.protocol.reset_seconds + self.human.reaction_time(self.human_rng), "button_down"
        )
        return self.signals()

    def now(self) -> float:
        return self.t

    def start(self, action: str) -> None:
        d = self.d
        self.motion_done = False
        self._sig = None
        if action == "wait":
            self.motion_done = True
            return
        if action == "go_to_human":
            if self.loc == HOME:
                self.loc = MOVING
                self._schedule(self._motion(d.go_to_human), "motion_end:go", "motion")
                self._changed()
            else:
                self._schedule(0.1, "motion_end:none", "motion")
            return
        if action in ("drop", "serve"):
            if self.loc == HOME:
                self._schedule(
                    self._motion(d.orient_at_home), f"motion_end:{action}@home", "motion"
                )
            elif self.loc == MOVING:
                self._schedule(
                    self._motion(d.orient_and_arrive), f"motion_end:{action}@human", "motion"
                )
            else:  # already there: only the wrist turns
                self._schedule(
                    self._motion(d.orient_at_home), f"motion_end:{action}@human", "motion"
                )
            return
        if action == "open_partial":
            dur = self._motion(d.open_partial) if self.closure > self.partial else 0.1
            self._schedule(dur, "motion_end:open_partial", "motion")
            return
        if action == "open_full":
            self._schedule(self._motion(d.open_full), "motion_end:open_full", "motion")
            return
        raise ValueError(f"unknown action {action!r}")

    def advance(self, until: Until, timeout: float) -> Signals:
        t_end = self.t + max(0.0, timeout)
        heap = self._heap
        while True:
            sig = self.signals()
            if until(sig):
                return sig
            if not heap or heap[0][0] > t_end:
                self.t = t_end
                self._sig = None
                sig = self.signals()
                until(sig)
                return sig
            t, _, kind, key, gen = heapq.heappop(heap)
            if self._gen.get(key) != gen:
                continue  # superseded or cancelled
            self.t = max(self.t, t)
            self._sig = None
            self._handle(kind)

    def signals(self) -> Signals:
        sig = self._sig
        if sig is None:
            running = self.stage == RUNNING
            lost_for = (
                (self.t - self.lost_since) if (running and self.lost_since is not None) else 0.0
            )
            sig = Signals(
                t=self.t,
                hand_position=self._in_pos if self.hand_in else self._out_pos,
                palm_normal=UP if self.palm_up else DOWN,
                ee_displacement_m=self.displacement,
                closure=self.closure,
                object_contacts=_CONTACTS[self.obj],
                human_grasping=self.grasping,
                motion_done=self.motion_done,
                task=TaskStatus(self.stage, self.tracking, lost_for, self.task_failed),
            )
            self._sig = sig
        return sig

    def end_episode(self, score: float) -> None:
        self.stage = DONE
        self._sig = None
        self.human.end_episode(score)

    def stop(self) -> None:
        self._heap.clear()
        self.motion_done = True
        self._sig = None

    # -- events -----------------------------------------------------------------------
    def _perception(self) -> Perception:
        running = self.stage == RUNNING
        t = self.t - self.t0 if running else -1.0
        return Perception(
            t=t,
            time_left=max(0.0, self.protocol.episode_seconds - t)
            if running
            else self.protocol.episode_seconds,
            robot_location=self.loc,
            robot_orientation=self.orient,
            closure=self.closure,
            object_state=_OBJECT_STATE[self.obj],
            object_falling=self.obj == FALLING,
            hand_in_ws=self.hand_in,
            palm_up=self.palm_up,
            grasping=self.grasping,
            pulling=self.pulling,
            task_stage=self.stage,
        )

    def _handle(self, kind: str) -> None:
        d = self.d
        if kind.startswith("motion_end:"):
            self._motion_end(kind[len("motion_end:") :])
        elif kind == "consult":
            self._consult_at = math.inf
            self._consult()
        elif kind == "button_down":
            self._schedule(self.protocol.hold_seconds, "button_full")
        elif kind == "button_full":
            self._schedule(self.human.reaction_time(self.human_rng), "button_up")
        elif kind == "button_up":
            self.stage = RUNNING
            self.t0 = self.t
            self._consult()
        elif kind == "hand_in":
            self.hand_in = True
            self._changed()
        elif kind == "hand_out":
            self.hand_in = False
            if self.obj == BOTH:
                self.obj = IN_ROBOT
            self.grasping = self.pulling = False
            self.displacement = 0.0
            self._changed()
        elif kind == "palm":
            self.palm_up = self.intent.palm_up
            self._changed()
        elif kind == "grasp_on":
            if self.intent.grasp and self._can_touch():
                self.grasping = True
                if self.obj == IN_ROBOT:
                    self.obj = BOTH
                elif self.obj == RESTING:
                    self.obj = WITH_HUMAN
                self._apply_pull()
                self._changed()
        elif kind == "pull_on":
            if self.pulling and self.obj == BOTH:
                if self.closure > 0.95:  # a closed hand holds: the arm yields instead
                    self.displacement = self.displaced_m
                    self._changed()
                else:
                    self._schedule(self._sample(d.slide_out), "slide_out")
        elif kind == "slide_out":
            if self.pulling and self.obj == BOTH and self.closure <= 0.95:
                self.obj = WITH_HUMAN
                self.displacement = 0.0
                self._changed()
        elif kind == "slip":
            if self.obj == IN_ROBOT and self.orient == "drop" and self.closure <= 0.95:
                self._release_falling()
        elif kind == "roll_off":
            if self.obj == RESTING:
                self._release_falling()
        elif kind == "land":
            if self.obj == FALLING:
                self.obj = (
                    WITH_HUMAN if self.catch_ok and self.hand_in and self.palm_up else ON_FLOOR
                )
                self._changed()
        elif kind == "track_fail":
            if self.stage == RUNNING and self.lost_since is not None:
                self.task_failed = True
                self._sig = None

    def _can_touch(self) -> bool:
        return self.hand_in and self.loc == AT_HUMAN and self.obj in (IN_ROBOT, RESTING, BOTH)

    def _motion_end(self, what: str) -> None:
        self.motion_done = True
        if what == "go":
            pass  # on the way; the orientation decision comes now
        elif what.endswith("@home"):
            self.orient = what.split("@")[0]
        elif what.endswith("@human"):
            self.orient = what.split("@")[0]
            self.loc = AT_HUMAN
        elif what == "open_partial":
            if self.closure > self.partial:
                self.closure = self.partial
                if self.obj == BOTH and self.pulling:
                    self._schedule(self._sample(self.d.slide_out), "slide_out")
                elif self.orient == "drop" and self.obj == IN_ROBOT:
                    self._schedule(float(self.rng.exponential(self.d.slip_mean)), "slip")
        elif what == "open_full":
            self.closure = 0.0
            self.displacement = 0.0
            if self.obj == BOTH:
                self.obj = WITH_HUMAN
            elif self.obj == IN_ROBOT:
                if self.orient == "serve" and self.loc == AT_HUMAN:
                    self.obj = RESTING
                    self._schedule(float(self.rng.exponential(self.d.roll_off_mean)), "roll_off")
                else:
                    self._release_falling()
        self._changed()

    def _release_falling(self) -> None:
        beneath = self.hand_in and self.palm_up and self.loc == AT_HUMAN
        skill = getattr(self.human, "catch_skill", 0.9)
        self.catch_ok = beneath and float(self.rng.random()) < skill
        self.obj = FALLING
        self._schedule(self.d.catch_fall if beneath else self.d.fall, "land")
        self._changed()

    def _apply_pull(self) -> None:
        if self.pulling and self.obj == BOTH:
            self._schedule(self._sample(self.d.pull_build), "pull_on")

    def _consult(self) -> None:
        intent = self.human.act(
            self._perception(), self.t - self.t0 if self.stage == RUNNING else -1.0
        )
        self.intent = intent
        d = self.d
        if self.stage != RUNNING:
            return
        if intent.hand_in_ws and not self.hand_in:
            self._cancel("hand_out")
            if not self._pending("hand_in"):
                self._schedule(self._sample(d.hand_enter), "hand_in")
        elif not intent.hand_in_ws and self.hand_in:
            self._cancel("hand_in")
            if not self._pending("hand_out"):
                self._schedule(self._sample(d.hand_leave), "hand_out")
        else:
            self._cancel("hand_in" if self.hand_in else "hand_out")
        if intent.palm_up != self.palm_up:
            if not self._pending("palm"):
                self._schedule(self._sample(d.palm_turn), "palm")
        else:
            self._cancel("palm")
        if intent.grasp and not self.grasping:
            if self._can_touch() and not self._pending("grasp_on"):
                self._schedule(self._sample(d.grasp), "grasp_on")
        elif not intent.grasp and self.grasping:
            self.grasping = False
            self.pulling = False
            self.displacement = 0.0
            if self.obj == BOTH:
                self.obj = IN_ROBOT
            self._sig = None
        was_pulling = self.pulling
        self.pulling = intent.pull and (self.grasping or intent.grasp)
        if self.pulling and not was_pulling and self.grasping:
            self._apply_pull()
        if not self.pulling and self.displacement:
            self.displacement = 0.0
            self._sig = None
        if intent.tracking != self.tracking:
            self.tracking = intent.tracking
            if not intent.tracking:
                self.lost_since = self.t
                self._schedule(self.protocol.track_grace_seconds + 1e-6, "track_fail")
            else:
                self.lost_since = None
                self._cancel("track_fail")
            self._sig = None
        if intent.reconsider_after is not None:
            when = self.t + max(intent.reconsider_after, 1e-3)
            if when < self._consult_at:
                self._consult_at = when
                self._schedule(when - self.t, "consult")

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
