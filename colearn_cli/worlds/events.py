"""Event-level handover world: sampled durations, no physics, a discrete-event clock; very fast.

The robot's motions, the human's hand and the object change only at events; between events
nothing happens, so `advance` jumps from one event to the next. The physical semantics are
the ones every world shares (docs/worlds.md): a released object falls in drop orientation
(caught by a palm-up hand beneath it, else it hits the floor), rests on the open palm in serve
orientation, slides out of a partly open hand when pulled, and displaces a closed hand.
"""

from __future__ import annotations

import math
from heapq import heappop

from colearn_cli.core.humans import AT_HUMAN, HOME, MOVING
from colearn_cli.core.records import mypyc_attr
from colearn_cli.core.signals import (
    DONE,
    RUNNING,
    Signals,
    TaskStatus,
)
from colearn_cli.core.world import Until, World
from colearn_cli.worlds.event_hand import RobotHand
from colearn_cli.worlds.event_state import (
    _CONTACTS,
    BOTH,
    DOWN,
    FALLING,
    IN_ROBOT,
    ON_FLOOR,
    RESTING,
    UP,
    WITH_HUMAN,
    Durations,
)

__all__ = ["Durations", "EventWorld"]


# tests subclass it from source: the compiled build (colearn_cli/compiled.py) lets them
@mypyc_attr(allow_interpreted_subclasses=True)
class EventWorld(RobotHand, World):
    """The handover as discrete events in simulated time, with a simulated human.

    The state and the event queue are in worlds/event_state.py, the human's side in
    worlds/event_human.py, the robot hand's openings in worlds/event_hand.py; this class is
    the World seam and the object's and robot's events.
    """

    name = "events"

    # -- the seam -----------------------------------------------------------------------
    def reset(self) -> Signals:
        self._reset_state()
        self.human.begin_episode(self._hdraw)
        # the robot goes back home and takes the object (reset_seconds); then the human presses
        # the button after a reaction
        self._schedule(self._reset_s + self.human.reaction_time(self._hdraw), "button_down")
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
            self.heading = action  # the wrist turns on the way: the person sees it coming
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
            self._open_partial()
            return
        if action == "open_full":
            self._open_full()
            return
        raise ValueError(f"unknown action {action!r}")

    def advance(self, until: Until, timeout: float) -> Signals:
        t_end = self.t + max(0.0, timeout)
        heap, gens, queued = self._heap, self._gen, self._queued
        handle, signals = self._handle, self.signals
        quiet = getattr(until, "quiet", None)  # judges a time alone (core/world.py: quiet)
        sig = signals()
        if until(sig):
            return sig
        while True:
            if not heap or heap[0][0] > t_end:
                self.t = t_end
                self._sig = None
                sig = signals()
                until(sig)
                return sig
            t, _, kind, key, gen = heappop(heap)  # EventState._pop, inline
            if queued.get(key) == gen:
                del queued[key]
            if gens.get(key) != gen:
                continue  # superseded or cancelled: nothing changed, `until` has seen it all
            if t > self.t:
                self.t = t
            shown = self._sig  # what `until` was shown last: every handler that changes any
            handle(kind)  # of it clears _sig (a consultation that changes nothing does not)
            if (
                quiet is not None
                and self._sig is shown
                and (self.lost_since is None or self.stage != RUNNING)  # lost_for_s runs on
            ):
                if quiet(self.t):
                    self._sig = None
                    return signals()
                continue
            self._sig = None
            sig = signals()
            if until(sig):
                return sig

    def signals(self) -> Signals:
        sig = self._sig
        if sig is None:
            stage = self.stage
            lost_since = self.lost_since
            lost_for = (
                (self.t - lost_since) if (stage == RUNNING and lost_since is not None) else 0.0
            )
            task = self._task  # the last status object again while nothing in it changed
            if (
                task is None
                or task.stage != stage
                or task.tracking != self.tracking
                or task.lost_for_s != lost_for
                or task.failed != self.task_failed
            ):
                task = self._task = TaskStatus(stage, self.tracking, lost_for, self.task_failed)
            sig = self._sig = Signals(
                self.t,  # t
                self._in_pos if self.hand_in else self._out_pos,  # hand_position
                UP if self.palm_up else DOWN,  # palm_normal
                self.displacement,  # ee_displacement_m
                self.closure,  # closure
                _CONTACTS[self.obj],  # object_contacts
                self.grasping,  # human_grasping
                self.motion_done,  # motion_done
                task,
            )
        return sig

    def end_episode(self, score: float) -> None:
        self.stage = DONE
        self._sig = None
        self.human.end_episode(score)

    def stop(self) -> None:
        self._hold_as_is()
        self._heap.clear()
        self._queued.clear()
        self.motion_done = True
        self._sig = None

    # -- events -----------------------------------------------------------------------
    def _handle(self, kind: str) -> None:
        d = self.d
        if self._opening is not None:  # the closure on its straight line (core/hand.py)
            self._track_closure()
        if kind == "consult":  # a third of all events: first
            self._consult_at = math.inf
            self._consult()
        elif kind.startswith("motion_end:"):
            self._motion_end(kind[len("motion_end:") :])
        elif kind == "button_down":
            # held for hold_seconds the bar is full and the button comes up; released too soon
            # the bar empties and the human presses again after a reaction
            hold = self._hold_s
            held = self.human.hold_attempt(self._hdraw, hold)
            if held >= hold:
                self._schedule(held, "button_up")
            else:
                self._schedule(held + self.human.reaction_time(self._hdraw), "button_down")
        elif kind == "button_up":
            self.stage = RUNNING
            self.t0 = self.t
            self._sig = None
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
                elif self._opening is None:  # an opening under way lets it go at its end
                    self._schedule(self._sample(d.slide_out), "slide_out")
        elif kind == "slide_out":
            if self.pulling and self.obj == BOTH and self.closure <= 0.95:
                self.displacement = 0.0
                self._receive(released=False)
        elif kind == "slip":
            if self.obj == IN_ROBOT and self.orient == "drop" and self.closure <= 0.95:
                self._release_falling()
        elif kind == "roll_off":
            if self.obj == RESTING:
                self._release_falling()
        elif kind == "release":  # the fingers no longer wrap the object
            self._release()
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

    def _motion_end(self, what: str) -> None:
        self.motion_done = True
        if what == "go":
            pass  # on the way; the orientation decision comes now
        elif what.endswith("@home"):
            self.orient = what.split("@")[0]
        elif what.endswith("@human"):
            self.orient = what.split("@")[0]
            self.loc = AT_HUMAN
        elif what in ("open_partial", "open_full"):
            self._opened(what)
        self._changed()
