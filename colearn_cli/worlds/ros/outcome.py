"""The object's state on the real robot, inferred per episode from the hand closure and the glove.

Object contacts cannot be sensed on the real robot. `EpisodeOutcome` holds what one episode has
seen of the object; the world makes a new one when an episode starts (the end of its reset), so
nothing observed before (the move home after a handover, the hand still open and the human still
there) can mark it. The experimenter's mark (`success`, `drop`) overrides the inference.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

from colearn_cli.core.signals import FLOOR, HUMAN_HAND, ROBOT_HAND, DetectRules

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

    def judge(
        self,
        t: float,
        closure: float,
        hand_at_object: bool,
        grasping: bool,
        grasp_signal: bool | None,
        rules: DetectRules,
        hw: Any,
        hand_and_tcp: Callable[[], tuple[object, object]],
    ) -> frozenset[str]:
        """`contacts` with the hardware profile's outcome settings."""
        return self.contacts(
            t,
            closure,
            hand_at_object,
            grasping,
            grasp_signal,
            rules=rules,
            inferred=hw["outcome.mode"] == "inferred",
            fall_s=float(hw["outcome.fall_s"]),
            take_away_m=float(hw["calibration.take_away_m"]),
            hand_and_tcp=hand_and_tcp,
        )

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
