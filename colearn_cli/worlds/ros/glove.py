"""The glove adapter: the tracked hand's pose (ROS PoseStamped or NatNet) in the robot base frame.

It turns the glove rigid body's pose into the hand position and palm normal with the profile's
calibration (p_base = rotation @ p_tracker + translation_m), feeds every frame to the watchdog
and keeps the latest trustworthy one, and queues each for the outcome's judge (frames.py). Its
interface to the world: `state()` (a copy of the latest frame) and the callbacks `on_msg`,
`on_grasp`, `on_natnet_sample`, `on_frame`.
"""

from __future__ import annotations

import math
import threading
from collections.abc import Callable
from dataclasses import dataclass, replace
from typing import Any

import numpy as np

from colearn_cli.worlds import rosmsg
from colearn_cli.worlds.hardware import HardwareProfile
from colearn_cli.worlds.ros.feed import Feed
from colearn_cli.worlds.ros.frames import GLOVE, GRASP, Frames
from colearn_cli.worlds.watchdog import TRACKING


@dataclass
class GloveState:
    t: float | None = None
    position: tuple[float, float, float] | None = None  # robot base frame
    normal: tuple[float, float, float] | None = None
    valid: bool = False
    grasp: bool | None = None  # None: the glove has no grasp signal


class Glove:
    def __init__(
        self,
        hw: HardwareProfile,
        feed: Feed,
        lock: threading.RLock,
        clock: Callable[[], float],
        frames: Frames | None = None,
    ) -> None:
        self.hw = hw
        self.feed = feed
        self.lock = lock
        self.clock = clock
        self.frames = frames if frames is not None else Frames()
        self._R = np.array(hw["calibration.rotation"], float)
        self._t = np.array(hw["calibration.translation_m"], float)
        axis = np.array(hw["calibration.palm_axis"], float)
        self._palm_axis = axis / np.linalg.norm(axis)
        self.latest = GloveState()
        self._seq = 0
        self._last_raw: tuple | None = None

    def state(self) -> GloveState:
        with self.lock:
            return replace(self.latest)

    def at(self, g: GloveState, ee: Any) -> tuple[bool, bool]:
        """Whether the glove is at the robot hand (`ee`), and whether it grasps there (without a
        grasp signal, being there counts as grasping)."""
        there = bool(
            g.valid
            and g.position is not None
            and ee is not None
            and math.dist(g.position, ee) <= float(self.hw["calibration.grasp_radius_m"])
        )
        return there, (there if g.grasp is None else bool(g.grasp and there))

    def open_natnet(self) -> Any:
        from colearn_cli.worlds.natnet import NatNetReceiver, parse_version  # noqa: PLC0415

        hw = self.hw
        return NatNetReceiver(
            int(hw["glove.rigid_body_id"]),
            parse_version(hw["glove.natnet_version"]),
            self.on_natnet_sample,
            local=hw["glove.natnet_local"],
            data_port=int(hw["glove.natnet_data_port"]),
            multicast=hw["glove.natnet_multicast"],
            server=hw["glove.natnet_server"],
            command_port=int(hw["glove.natnet_command_port"]),
        )

    def on_grasp(self, msg: dict) -> None:
        t = self.clock()
        grasp = rosmsg.read_bool(msg)
        with self.lock:
            self.latest.grasp = grasp
        self.frames.add(GRASP, t, grasp)  # std_msgs/Bool has no stamp: placed at its receipt

    def on_msg(self, msg: dict) -> None:
        t = self.clock()
        try:
            p = rosmsg.read_pose(msg, self.hw["glove.pose_type"])
        except rosmsg.MessageError as exc:
            self.feed.lost(TRACKING, t, f"unreadable message ({exc})")
            return
        stamp = measured = p.stamp
        if stamp is None:
            # unstamped publishers: a pose repeated bit for bit is a frozen tracker, not a still hand
            raw = p.position + p.orientation
            if raw != self._last_raw:
                self._seq += 1
            self._last_raw = raw
            stamp = float(self._seq)
        self.on_frame(t, p.position, p.orientation, valid=True, stamp=stamp, measured=measured)

    def on_natnet_sample(self, sample: Any) -> None:
        """A NatNet frame (natnet.Sample): the glove's rigid body, or a frame without it."""
        body = sample.body
        t = self.clock()  # the world's clock, which may not be the receiver's monotonic one
        if body is None:
            self.on_frame(t, None, None, valid=False, stamp=float(sample.frame))
        else:
            self.on_frame(
                t, body.position, body.orientation, valid=body.valid, stamp=float(sample.frame)
            )

    def on_frame(
        self,
        t: float,
        position: Any,
        orientation: Any,
        *,
        valid: bool,
        stamp: float | None,
        measured: float | None = None,
    ) -> None:
        """One glove frame in the tracker's frame; transformed to the robot base frame here.

        `stamp` is what the watchdog checks for freshness (a time or a frame number);
        `measured` the frame's time stamp in seconds, when it has one (NatNet frame numbers and
        unstamped poses do not: the judge places those at their receipt)."""
        base_p: tuple[float, float, float] | None = None
        normal: tuple[float, float, float] | None = None
        values: tuple[float, ...] = ()
        if valid and position is not None and orientation is not None:
            values = tuple(position) + tuple(orientation)
            if all(math.isfinite(v) for v in values):
                try:
                    rot = rosmsg.quat_to_matrix(orientation)
                except rosmsg.MessageError:
                    valid = False
                else:
                    bp = self._R @ np.array(position, float) + self._t
                    n = self._R @ (rot @ self._palm_axis)
                    base_p = (float(bp[0]), float(bp[1]), float(bp[2]))
                    normal = tuple(float(x) for x in n / np.linalg.norm(n))  # type: ignore[assignment]
        trip = self.feed.feed(
            TRACKING, t, values, stamp=stamp, position=base_p, valid=valid and base_p is not None
        )
        if trip is None:
            with self.lock:
                g = self.latest
                if valid and base_p is not None:
                    g.position, g.normal, g.valid, g.t = base_p, normal, True, t
                elif not valid:
                    g.position, g.normal, g.valid, g.t = None, None, False, t
            if valid and base_p is not None:
                self.frames.add(GLOVE, t, (base_p, normal, True), measured)
            elif not valid:
                self.frames.add(GLOVE, t, (None, None, False), measured)
