"""The robot hand of the event world: its openings on core/hand.py's timeline, as events.

An opening starts at the robot's command (the person feels the hand set off: a perceived
change, `Perception.hand_moving`), moves the closure along a straight line that every event
on the way reads (`_track_closure`), lets go of a held object when the closure reaches
`HOLDS_ABOVE` (open_full's `release` event) and ends at its target (`motion_end`). PyBullet's
hand moves the same way tick by tick (worlds/pybullet_motion.py).
"""

from __future__ import annotations

from colearn_cli.core.hand import HOLDS_ABOVE, closure_at, travel_seconds
from colearn_cli.core.humans import AT_HUMAN
from colearn_cli.core.records import mypyc_attr
from colearn_cli.worlds.event_human import SimulatedHand
from colearn_cli.worlds.event_state import BOTH, FALLING, IN_ROBOT, RESTING


# a base of EventWorld, which tests subclass from source: the compiled build lets them
@mypyc_attr(allow_interpreted_subclasses=True)
class RobotHand(SimulatedHand):
    """The event world's robot hand: openings, the release, a fall from the hand."""

    def _open_partial(self) -> None:
        c = self.closure
        if c > self.partial:  # the hand sets off: the person feels it open
            self._opening = (self.t, c, self.partial)
            dt = travel_seconds(c, self.partial, self.speed)
            self._schedule(dt, "motion_end:open_partial", "motion")
            self._changed()
        else:  # already as open as asked
            self._schedule(0.1, "motion_end:open_partial", "motion")

    def _open_full(self) -> None:
        c = self.closure
        self._opening = (self.t, c, 0.0)
        # the fingers let go of the object at HOLDS_ABOVE, the hand is open at 0
        self._schedule(travel_seconds(c, min(c, HOLDS_ABOVE), self.speed), "release")
        self._schedule(travel_seconds(c, 0.0, self.speed), "motion_end:open_full", "motion")
        self._changed()

    def _track_closure(self) -> None:
        """The closure now, on the opening's straight line."""
        if self._opening is not None:
            t0, frm, to = self._opening
            c = closure_at(frm, to, self.t - t0, self.speed)
            if c != self.closure:
                self.closure = c
                self._sig = None

    def _hold_as_is(self) -> None:
        """A stop: the hand stays as open as it is."""
        self._track_closure()
        self._opening = None

    def _release(self) -> None:
        """The fingers no longer wrap the object: the person's if they hold it, else it rests
        on a palm served up at the human, else it falls."""
        self.displacement = 0.0
        if self.obj == BOTH:
            self._receive(released=True)
        elif self.obj == IN_ROBOT:
            if self.orient == "serve" and self.loc == AT_HUMAN:
                self.obj = RESTING
                self._schedule(float(self._draw.exponential(self.d.roll_off_mean)), "roll_off")
                self._changed()
            else:
                self._release_falling()

    def _opened(self, what: str) -> None:
        """An opening's end: the closure at its target; a pulled object slides out of a hand
        now partly open, one held palm down may slip."""
        if what == "open_partial":
            if self._opening is not None:
                self._opening = None
                self.closure = self.partial
                if self.obj == BOTH and self.pulling:
                    self._schedule(self._sample(self.d.slide_out), "slide_out")
                elif self.orient == "drop" and self.obj == IN_ROBOT:
                    self._schedule(float(self._draw.exponential(self.d.slip_mean)), "slip")
        elif what == "open_full":  # the object left at the release, before this
            self._opening = None
            self.closure = 0.0

    def _release_falling(self) -> None:
        # a palm held up waits beneath the object, unless the hand is reaching to grasp it (it
        # is beside the object then, as in the PyBullet world): what falls misses it
        beneath = self.hand_in and self.palm_up and self.loc == AT_HUMAN and not self.intent.grasp
        # let go: the robot is opening fully (else the object slipped from a partly open hand)
        let_go = (self._opening[2] if self._opening is not None else self.closure) == 0.0
        self.catch_ok = beneath and self.human.catches(self.rng, let_go)
        self.obj = FALLING
        self._schedule(self.d.catch_fall if beneath else self.d.fall, "land")
        self._changed()
