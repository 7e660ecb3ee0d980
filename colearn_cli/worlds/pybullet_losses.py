"""What the robot's hand loses by itself in the PyBullet scene, with the event world's meaning.

The shared semantics (docs/worlds.md): a partly open hand held palm down (drop) may lose the
object after a while, and an object left on the open palm after `serve` + `open_full` lies
there until the person takes it, or rolls off. A rigid cube in a fixed-force grip or on a flat
plate does neither, so without this part a PyBullet robot's half-open drop or open serve never
failed and a person who does not take from an open palm let the 20 s clock run out instead (a
robot-liable timeout where the event world has a robot-liable drop: longer episodes, fewer in a
set, and a serve that always worked). The moments are drawn from the world's random stream
with the event world's means (worlds/event_state.py `Durations.slip_mean`, `roll_off_mean`),
from the instant the opening motion completes, as the event world schedules them.
"""

from __future__ import annotations

import math
from collections.abc import Callable

import numpy as np

from colearn_cli.core.humans import AT_HUMAN
from colearn_cli.worlds.event_state import Durations
from colearn_cli.worlds.pybullet_motion import Motions
from colearn_cli.worlds.pybullet_scene import Scene

_D = Durations()
#: mean s until a partly open hand, palm down, loses the object it alone holds
SLIP_MEAN_S = _D.slip_mean
#: mean s until an object left on the robot's open palm (serve) rolls off it
ROLL_OFF_MEAN_S = _D.roll_off_mean


def collides(scene: Scene, a: int, b: int, yes: bool) -> None:
    """Whether bodies `a` and `b` collide (False: the one falls clear of the other)."""
    scene._pb.setCollisionFilterPair(a, b, -1, -1, int(yes), physicsClientId=scene.cid)


class HandLosses:
    """The slip of a partly open hand palm down, the roll-off of an object on the open palm."""

    def __init__(
        self,
        scene: Scene,
        motions: Motions,
        rng: np.random.Generator,
        on_fall: Callable[[bool], None],
    ) -> None:
        self.scene, self.motions, self.rng = scene, motions, rng
        #: told whenever the object leaves the robot's hand with nobody holding it, to fall
        #: (True: the robot opened fully; False: it slipped from a partly open hand)
        self.on_fall = on_fall
        self.rolled = False
        self.reset()

    def reset(self) -> None:
        if self.rolled:  # the object and the robot's hand collide again
            collides(self.scene, self.scene.robot_hand, self.scene.object, True)
        self.slip_at = math.inf
        self.roll_at = math.inf
        self.rolled = False
        self.gripped = self.scene.grip is not None

    def stop(self) -> None:
        """After a stop nothing is scheduled any more (the event world clears its queue)."""
        self.slip_at = self.roll_at = math.inf

    def _on_palm(self) -> bool:
        """The object lies on the robot's hand, which no longer grips it."""
        scene = self.scene
        return scene.grip is None and bool(
            scene._pb.getContactPoints(scene.object, scene.robot_hand, physicsClientId=scene.cid)
        )

    def after_tick(self, t: float) -> None:
        """After the physics of a tick at `t`: what the hand loses now, and when it will."""
        scene, motions = self.scene, self.motions
        opened, motions.opened = motions.opened, None
        alone = scene.human_grip is None  # nobody else holds the object
        if opened == "open_partial" and motions.orient == "drop" and scene.grip is not None:
            if alone:
                self.slip_at = t + float(self.rng.exponential(SLIP_MEAN_S))
        elif opened == "open_full":
            resting = (
                alone and motions.orient == "serve" and motions.loc == AT_HUMAN and self._on_palm()
            )
            if resting:
                self.roll_at = t + float(self.rng.exponential(ROLL_OFF_MEAN_S))
        if t >= self.slip_at - 1e-9:
            self.slip_at = math.inf
            held = scene.grip is not None and motions.closure <= 0.95 and motions.orient == "drop"
            if held and alone:
                scene.release_grip()  # it slips from the half-open fingers and falls
        if t >= self.roll_at - 1e-9:
            self.roll_at = math.inf
            if alone and self._on_palm():
                # it rolls off the open palm: falls clear of it, into a palm held beneath or to
                # the floor (as the event world's roll-off)
                collides(scene, scene.robot_hand, scene.object, False)
                self.rolled = True
                self.on_fall(True)
        gripped, self.gripped = self.gripped, scene.grip is not None
        if gripped and scene.grip is None and alone:
            # the hand let go of the object nobody else holds: it falls, unless it lies on the
            # open palm (serve, at the human), where it may roll off later
            served = motions.orient == "serve" and motions.loc == AT_HUMAN
            if not (served and self._on_palm()):
                self.on_fall(motions.closure_target == 0.0)
