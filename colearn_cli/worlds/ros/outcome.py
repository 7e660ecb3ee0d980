"""The object's state on the real robot, inferred per episode from the hand closure and the glove.

Object contacts cannot be sensed on the real robot. `EpisodeOutcome` holds what one episode has
seen of the object; the world makes a new one when an episode starts (the end of its reset), so
nothing observed before (the move home after a handover, the hand still open and the human still
there) can mark it. The experimenter's mark (`success`, `drop`) overrides the inference.
`Judge` feeds it every received frame in the order the frames were measured (frames.py).
"""

from __future__ import annotations

import math
import threading
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

from colearn_cli.core.signals import FLOOR, HUMAN_HAND, ROBOT_HAND, DetectRules
from colearn_cli.worlds.ros.frames import ARM, CLOSURE, GLOVE, GRASP, Frames
from colearn_cli.worlds.ros.glove import GloveState

SUCCESS = "success"
DROP = "drop"
MARKS = (SUCCESS, DROP)


@dataclass
class EpisodeOutcome:
    """What one episode has seen of the object, and how its contacts are inferred."""

    mark: str | None = None  # the experimenter's judgement
    released_at: float | None = None
    taken: bool = False
    was_at_object_open: bool = False

    def contacts(
        self,
        t: float,
        closure: float,
        hand_at_object: bool,
        grasping: bool,
        grasp_signal: bool | None,
        *,
        rules: DetectRules,
        inferred: bool,
        fall_s: float,
        take_away_m: float,
        hand_and_tcp: Callable[[], tuple[object, object]],
    ) -> frozenset[str]:
        """Object contacts inferred from closure and glove (the real robot cannot sense them).

        - the robot hand holds the object while its closure is above the holding threshold and
          the object has not been taken or released;
        - the human hand touches it when the glove is at the robot hand (and, with a grasp
          signal, grasps);
        - released (closure at or below the threshold) with the human at the object: the human
          holds it; released with nobody there: on the floor after `fall_s`;
        - a partly open hand that the grasping glove leaves by more than `take_away_m` after
          being at the object: the human took it out (strategy S3).
        The experimenter's mark overrides all of it; with `inferred` False only the mark decides.
        `hand_and_tcp()` gives the glove position and the robot hand's, when they are needed.
        """
        if self.mark == SUCCESS:
            return frozenset({HUMAN_HAND})
        if self.mark == DROP:
            return frozenset({FLOOR})
        holds = closure > rules.holds_above
        contacts: set[str] = set()
        if not holds and self.released_at is None:
            self.released_at = t
            if hand_at_object and grasping:
                self.taken = True
        if self.taken and inferred:
            return frozenset({HUMAN_HAND})
        if holds:
            contacts.add(ROBOT_HAND)
            if hand_at_object and grasping:
                contacts.add(HUMAN_HAND)
            partly_open = closure <= rules.closed_above
            if partly_open and hand_at_object and grasping:
                self.was_at_object_open = True
            elif partly_open and self.was_at_object_open and grasp_signal is not False and inferred:
                # without a grasp signal a hand that leaves the open hand after being at the
                # object is taken to carry it (the experimenter's mark corrects a wrong guess)
                pos, tcp = hand_and_tcp()
                if (
                    pos is not None and tcp is not None and math.dist(pos, tcp) > take_away_m  # type: ignore[arg-type]
                ):
                    self.taken = True
                    return frozenset({HUMAN_HAND})
            return frozenset(contacts)
        if not inferred:
            return frozenset()
        if hand_at_object and grasping:
            self.taken = True
            return frozenset({HUMAN_HAND})
        if self.released_at is not None and t - self.released_at >= fall_s:
            return frozenset({FLOOR})
        return frozenset()  # falling


class Judge:
    """The episode's outcome judged frame by frame (frames.py), not from a look's latest values.

    It keeps its own view of the streams (the glove, its grasp signal, the closure, the tool
    position) as of the frame being judged, and judges the episode at every frame measured since
    the episode began, then once more at the look's time (for the fall time). Frames measured
    before `begin` only bring the view up to date. It has a lock of its own: a look that judges
    a long queue never holds up the receive thread (which takes the world's lock).
    """

    def __init__(
        self,
        frames: Frames,
        at: Callable[[GloveState, Any], tuple[bool, bool]],
        rules: DetectRules,
        hw: Any,
        closure: float = 1.0,
    ) -> None:
        self.frames = frames
        self.at = at
        self.rules = rules
        self.inferred = hw["outcome.mode"] == "inferred"
        self.fall_s = float(hw["outcome.fall_s"])
        self.take_away_m = float(hw["calibration.take_away_m"])
        self.glove = GloveState()
        self.closure = closure
        self.ee: Any = None
        self.since = -math.inf
        self._lock = threading.Lock()

    def begin(self, t: float) -> None:
        """An episode begins at `t`: what is queued was measured before it."""
        with self._lock:
            for _, _, kind, value in self.frames.take():
                self._see(kind, value)
            self.since = t

    def look(self, t: float, episode: EpisodeOutcome) -> frozenset[str]:
        """Judge `episode` at every queued frame in the order measured, then at `t`."""
        with self._lock:
            for at, _, kind, value in self.frames.take():
                self._see(kind, value)
                if at >= self.since:
                    self._judge(at, episode)
            return self._judge(t, episode)

    def _see(self, kind: str, value: Any) -> None:
        g = self.glove
        if kind == CLOSURE:
            self.closure = value
        elif kind == ARM:
            self.ee = value
        elif kind == GLOVE:
            g.position, g.normal, g.valid = value
        elif kind == GRASP:
            g.grasp = value

    def _judge(self, t: float, episode: EpisodeOutcome) -> frozenset[str]:
        hand_at_object, grasping = self.at(self.glove, self.ee)
        return episode.contacts(
            t,
            self.closure,
            hand_at_object,
            grasping,
            self.glove.grasp,
            rules=self.rules,
            inferred=self.inferred,
            fall_s=self.fall_s,
            take_away_m=self.take_away_m,
            hand_and_tcp=lambda: (self.glove.position, self.ee),
        )
