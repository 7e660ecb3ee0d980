"""The seven actions as predetermined motions of the real arm and hand (the simulation's moves).

go_to_human sets off `en_route` of the way towards the handover point; drop / serve arrive there
turned palm down / up (at home, for the flat learner, they only turn); the hand opens to the
protocol's partial closure or fully. The handover point is above the human hand if it is in the
workspace (follow_hand), else the fixed one; clamped into the reach box, kept once chosen.
"""

from __future__ import annotations

import threading
from collections.abc import Callable

import numpy as np

from colearn_cli.core import spaces
from colearn_cli.core.humans import AT_HUMAN, HOME, MOVING
from colearn_cli.core.signals import Workspace
from colearn_cli.worlds.hardware import HardwareProfile
from colearn_cli.worlds.ros.arm import Arm
from colearn_cli.worlds.ros.glove import Glove
from colearn_cli.worlds.ros.hand import Hand


class Actions:
    def __init__(
        self,
        hw: HardwareProfile,
        arm: Arm,
        hand: Hand,
        glove: Glove,
        workspace: Workspace,
        partial_closure: float,
        lock: threading.RLock,
        announce: Callable[[dict], None] | None,
    ) -> None:
        self.hw = hw
        self.arm = arm
        self.hand = hand
        self.glove = glove
        self.workspace = workspace
        self.partial_closure = partial_closure
        self.lock = lock
        self.announce = announce  # publishes each action on bridge.action_topic
        self.action: str | None = None
        self.loc = HOME  # home | moving | at_human, as the simulated worlds name it
        self.orient: str | None = None
        self.handover: tuple[float, float, float] | None = None

    def robot_state(self) -> dict[str, str | None]:
        with self.lock:
            return {"location": self.loc, "orientation": self.orient, "action": self.action}

    def go_home(self) -> None:
        hw = self.hw
        with self.lock:
            self.loc, self.orient, self.handover = HOME, None, None
        if self.arm.joint_mode:
            self.arm.move_to(tuple(hw["poses.home_joints"]))
        else:
            self.arm.move_to(tuple(hw["poses.home_position"]), tuple(hw["poses.home_orientation"]))

    def handover_target(self) -> tuple[float, float, float]:
        hw = self.hw
        with self.lock:
            if self.handover is not None:
                return self.handover
        g = self.glove.state()
        hand = g.position if g.valid else None
        target = tuple(hw["poses.handover_position"])
        if hw["poses.follow_hand"] and hand is not None and self.workspace.contains(hand):
            target = (hand[0], hand[1], hand[2] + float(hw["poses.catch_above_m"]))
        lo, hi = hw["poses.reach_lo"], hw["poses.reach_hi"]
        clamped = tuple(min(max(v, a), b) for v, a, b in zip(target, lo, hi))
        with self.lock:
            self.handover = clamped  # type: ignore[assignment]
        return clamped  # type: ignore[return-value]

    def start(self, action: str) -> None:
        action = spaces.physical_action(action)
        if action not in spaces.ACTIONS:
            raise ValueError(f"unknown action {action!r}; allowed: {', '.join(spaces.ACTIONS)}")
        hw = self.hw
        with self.lock:
            self.action = action
            loc = self.loc
        if self.announce is not None:
            self.announce({"data": action})
        if action == spaces.WAIT:
            return
        if action == spaces.GO_TO_HUMAN:
            if loc != HOME:
                return  # already on the way or there: nothing to do
            f = float(hw["poses.en_route"])
            if self.arm.joint_mode:
                home, there = (
                    np.array(hw["poses.home_joints"]),
                    np.array(hw["poses.handover_joints"]),
                )
            else:
                home, there = np.array(hw["poses.home_position"]), np.array(self.handover_target())
            via = tuple(float(x) for x in home + f * (there - home))
            self.arm.move_to(via, None)
            with self.lock:
                self.loc = MOVING
        elif action in (spaces.DROP, spaces.SERVE):
            self._turn(action, loc)
        elif action == spaces.OPEN_PARTIAL:
            with self.lock:
                already = self.hand.target <= self.partial_closure
            if not already:
                self.hand.command(self.partial_closure)
        elif action == spaces.OPEN_FULL:
            self.hand.command(0.0)

    def _turn(self, action: str, loc: str) -> None:
        hw = self.hw
        if self.arm.joint_mode:
            self.arm.move_to(tuple(hw[f"poses.{action}_joints"]))
            with self.lock:
                self.loc, self.orient = (AT_HUMAN if loc != HOME else HOME), action
            return
        orientation = tuple(hw[f"poses.{action}_orientation"])
        if loc == HOME:
            self.arm.move_to(tuple(hw["poses.home_position"]), orientation)
        else:
            if loc == MOVING:
                with self.lock:
                    self.handover = None  # the hand may have come in since the robot set off
            self.arm.move_to(self.handover_target(), orientation)
            with self.lock:
                self.loc = AT_HUMAN
        with self.lock:
            self.orient = action
