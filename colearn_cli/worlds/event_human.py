"""The event-level world's simulated human: what they perceive, and their intents as events.

`SimulatedHand._consult` asks the HumanModel what it wants now (hand in or out of the
workspace, palm up or down, grasp, pull, tracking the asteroid) and schedules the changes after
sampled durations; worlds/events.py handles those events when they fall due.
"""

from __future__ import annotations

from colearn_cli.core.humans import AT_HUMAN, Perception
from colearn_cli.core.records import mypyc_attr
from colearn_cli.core.signals import (
    RUNNING,
)
from colearn_cli.worlds.event_state import (
    _OBJECT_STATE,
    BOTH,
    FALLING,
    IN_ROBOT,
    RESTING,
    WITH_HUMAN,
    EventState,
)


# a base of EventWorld, which tests subclass from source: the compiled build lets them
@mypyc_attr(allow_interpreted_subclasses=True)
class SimulatedHand(EventState):
    """The human's side of the event world: perception in, scheduled hand events out."""

    def _perception(self) -> Perception:
        stage = self.stage
        episode_s = self._episode_s
        obj = self.obj
        if stage == RUNNING:
            t = self.t - self.t0
            left = max(0.0, episode_s - t)
        else:
            t, left = -1.0, episode_s
        return Perception(
            t,  # t
            left,  # time_left
            self.loc,  # robot_location
            self.heading or self.orient,  # robot_orientation
            self.closure,  # closure
            _OBJECT_STATE[obj],  # object_state
            obj == FALLING,  # object_falling
            self.hand_in,  # hand_in_ws
            self.palm_up,  # palm_up
            self.grasping,  # grasping
            self.pulling,  # pulling
            stage,  # task_stage
            self._opening is not None,  # hand_moving: on its way open (core/hand.py)
        )

    def _can_touch(self) -> bool:
        return self.hand_in and self.loc == AT_HUMAN and self.obj in (IN_ROBOT, RESTING, BOTH)

    def _receive(self, released: bool) -> None:
        """The object the human holds is theirs alone now, unless they fumble it."""
        if self.human.holds_on(self._hdraw, released, self.pulling):
            self.obj = WITH_HUMAN
        else:  # it slips from the fingers that touched it: human liable
            self.grasping = self.pulling = False
            self.catch_ok = False
            self.obj = FALLING
            self._schedule(self.d.fall, "land")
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
        else:  # self._cancel(...), inline: this runs at nearly every consultation
            key = "hand_in" if self.hand_in else "hand_out"
            if key in self._queued:
                self._gen[key] += 1
        if intent.palm_up != self.palm_up:
            if not self._pending("palm"):
                self._schedule(self._sample(d.palm_turn), "palm")
        elif "palm" in self._queued:  # self._cancel("palm"), inline
            self._gen["palm"] += 1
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
                self._schedule(self._grace_s + 1e-6, "track_fail")
            else:
                self.lost_since = None
                self._cancel("track_fail")
            self._sig = None
        if intent.reconsider_after is not None:
            when = self.t + max(intent.reconsider_after, 1e-3)
            if when < self._consult_at:
                self._consult_at = when
                self._schedule(when - self.t, "consult")
