"""The arm adapter: the iiwa's measured state in, speed-limited numbered set-points out.

Its interface to the world: `move_to(goal, orientation)`, `hold(kind)`, `displacement()` and
`arrived(t)`, the state callbacks `on_state` / `on_wrench`, and `start()` / `close()` of the
set-point streamer thread. Set-points go out every command period while a motion lasts, paced
so that they never exceed the speed limits over any window (motion.Pacer), never while a stream
is stale, and each only within its time-to-live and the epoch it was made in (a stop ends it).
"""

from __future__ import annotations

import math
import threading
from collections import deque
from collections.abc import Callable

import numpy as np

from colearn_cli.worlds import rosmsg
from colearn_cli.worlds.base import WorldError
from colearn_cli.worlds.hardware import (
    JOINT_STATE_TYPES,
    HardwareProfile,
    joint_command,
    normalise_type,
)
from colearn_cli.worlds.ros.bridge import Publish
from colearn_cli.worlds.ros.feed import Feed
from colearn_cli.worlds.ros.frames import ARM, Frames
from colearn_cli.worlds.ros.motion import Motion, Pacer, cartesian_motion, joint_motion
from colearn_cli.worlds.ros.setpoints import Streamer
from colearn_cli.worlds.watchdog import ROBOT

#: a motion is done when the arm is this close to its last set-point ...
ARRIVED_M = 0.005
ARRIVED_RAD = 0.03  # and turned to within this of its last orientation
#: ... or this long after the last set-point went out
SETTLE_S = 0.3


class Arm:
    def __init__(
        self,
        hw: HardwareProfile,
        feed: Feed,
        lock: threading.RLock,
        clock: Callable[[], float],
        commands: deque,
        connected: Callable[[], bool],
        speed: float = 1.0,
        frames: Frames | None = None,
    ) -> None:
        self.frames = frames if frames is not None else Frames()  # positions for the judge
        self.hw = hw
        self.feed = feed
        self.lock = lock
        self.clock = clock
        self.commands = commands
        self.connected = connected
        self.speed = speed
        self.publish: Publish | None = None
        self.joint_mode = joint_command(hw)
        self.state_is_joints = normalise_type(hw["arm.state_type"]) in JOINT_STATE_TYPES
        self.rate_hz = float(hw["arm.command_rate_hz"])
        self.pause_after_s = float(hw["watchdog.pause_after_s"])
        self.setpoint_ttl_s = float(hw["arm.setpoint_ttl_s"])
        self.pacer = Pacer(1.0 / self.rate_hz, float(hw["limits.speed_window_s"]))
        # the latest measured state, written by the bridge thread under the lock
        self.position: np.ndarray | None = None
        self.orientation: tuple[float, ...] | None = None
        self.joints: tuple[float, ...] | None = None
        self.force_n = 0.0
        # what is commanded
        self.setpoint: tuple[float, ...] | None = None  # position (cartesian) or joints
        self.setpoint_q: tuple[float, ...] | None = None  # orientation (cartesian)
        self.motion: Motion | None = None
        self.halted = False
        self.seq = 0  # the set-points' sequence number (header.seq)
        self.epoch = 0  # a stop ends an epoch: set-points of an old one are never written
        self.paused_ticks = 0  # command ticks that sent nothing because a stream was stale
        self.follow_within_s = float(hw["watchdog.follow_within_s"])
        self.origin: np.ndarray | None = None  # the measured position when the motion began
        self.path_m = 0.0  # how far the motion takes the tool
        self.streamer = Streamer(self)

    # ------------------------------------------------------------ state in (bridge thread)
    def on_state(self, msg: dict) -> None:
        t = self.clock()
        hw = self.hw
        try:
            if self.state_is_joints:
                r = rosmsg.read_joints(msg, hw["arm.state_type"], hw["arm.joint_names"])
                pos, rot = (
                    rosmsg.iiwa7_fk(r.positions, hw["arm.tool_offset_m"])
                    if all(math.isfinite(x) for x in r.positions)
                    else (np.full(3, math.nan), None)
                )
                stamp, joints = r.stamp, r.positions
                quat = rosmsg.matrix_to_quat(rot) if rot is not None else None
            else:
                p = rosmsg.read_pose(msg, hw["arm.state_type"])
                pos, stamp, joints, quat = np.array(p.position), p.stamp, None, p.orientation
        except rosmsg.MessageError as exc:
            self.feed.lost(ROBOT, t, f"unreadable message ({exc})")
            return
        if self.feed.feed(ROBOT, t, joints or (), stamp=stamp, position=tuple(pos)) is None:
            with self.lock:
                self.position, self.orientation, self.joints = pos, quat, joints
            self.frames.add(ARM, t, pos, stamp)

    def on_wrench(self, msg: dict) -> None:
        try:
            force, _ = rosmsg.read_force(msg, self.hw["arm.wrench_type"])
        except rosmsg.MessageError:
            return
        if math.isfinite(force):
            with self.lock:
                self.force_n = force
        else:
            self.feed.lost(ROBOT, self.clock(), "NaN in the wrench")

    # ------------------------------------------------------------ planning
    def move_to(
        self, goal: tuple[float, ...], orientation: tuple[float, ...] | None = None
    ) -> None:
        """A speed-limited straight motion from the current set-point to `goal` (a tool position
        with `orientation`, or 7 joint angles in joint mode)."""
        hw = self.hw
        with self.lock:
            self.origin = None if self.position is None else np.array(self.position, float)
            if self.joint_mode:
                start = self.setpoint or self.joints
                if start is None:
                    raise WorldError("no arm state yet: cannot plan a joint motion")
                self.motion = joint_motion(
                    start, goal, float(hw["limits.max_joint_speed_rad_s"]) * self.speed
                )
                tool = hw["arm.tool_offset_m"]
                p_start = rosmsg.iiwa7_fk(start, tool)[0]
                self.path_m = float(np.linalg.norm(rosmsg.iiwa7_fk(goal, tool)[0] - p_start))
                return
            p0 = self.setpoint or (tuple(self.position) if self.position is not None else None)
            q0 = self.setpoint_q or self.orientation or tuple(hw["poses.home_orientation"])
            if p0 is None:
                raise WorldError("no arm state yet: cannot plan a Cartesian motion")
            q1 = tuple(orientation) if orientation is not None else tuple(q0)
            self.motion = cartesian_motion(
                p0,
                q0,
                tuple(goal),
                q1,
                float(hw["limits.max_speed_m_s"]) * self.speed,
                float(hw["limits.max_angular_speed_rad_s"]) * self.speed,
            )
            if self.setpoint_q is None:
                self.setpoint_q = tuple(q0)
            self.path_m = math.dist(p0, goal)

    def replan(self, motion: Motion) -> None:
        """The same motion's goal again, from the current set-point (after dropped ones)."""
        self.move_to(motion.goal, motion.orientation_goal if not self.joint_mode else None)
        if self.motion is not None:
            self.motion.finished_at = None

    def moving(self) -> bool:
        with self.lock:
            return self.motion is not None and not self.motion.finished

    # ------------------------------------------------------------ judging the motion
    def displacement(self) -> float:
        """How far the measured end effector is from the commanded set-point, m."""
        with self.lock:
            ee = self.position
            if self.joint_mode:
                cmd = (
                    rosmsg.iiwa7_fk(self.setpoint, self.hw["arm.tool_offset_m"])[0]
                    if self.setpoint is not None
                    else None
                )
            else:
                cmd = np.array(self.setpoint) if self.setpoint is not None else None
            return float(np.linalg.norm(ee - cmd)) if ee is not None and cmd is not None else 0.0

    def arrived(self, t: float, displacement: float) -> bool:
        """The arm state confirms the motion: at its last set-point (and turned), or, SETTLE_S
        after it, having followed it (a pulled arm never quite arrives). Time alone never does."""
        with self.lock:
            turned = (
                self.joint_mode
                or self.orientation is None
                or self.setpoint_q is None
                or rosmsg.quat_angle(self.orientation, self.setpoint_q) <= ARRIVED_RAD
            )
            motion = self.motion
            if motion is None:
                return True
            if not motion.finished:
                return False
            if displacement <= ARRIVED_M and turned:
                return True
            settled = motion.finished_at is not None and t - motion.finished_at >= SETTLE_S
            return settled and self._followed(turned)

    def _followed(self, turned: bool) -> bool:
        """The measured arm went most of the way (a turn on the spot: it turned)."""
        if self.path_m < 2 * ARRIVED_M:
            return turned and not self.joint_mode
        return self._moved_m() >= 0.5 * self.path_m

    def _moved_m(self) -> float:
        if self.origin is None or self.position is None:
            return 0.0
        return float(np.linalg.norm(np.asarray(self.position) - self.origin))

    def stalled(self, t: float) -> str | None:
        """Why the arm has not followed its set-points, once `watchdog.follow_within_s` has passed
        since the last one went out without the arm state confirming it; else None."""
        displacement = self.displacement()
        with self.lock:
            motion = self.motion
            if motion is None or not motion.finished or motion.finished_at is None:
                return None
            waited = t - motion.finished_at
            if waited < self.follow_within_s or self.arrived(t, displacement):
                return None
            return (
                f"the arm did not follow its set-points: {displacement * 1000:.0f} mm from the "
                f"last one {waited:.1f} s after it went out, moved {self._moved_m() * 1000:.0f} mm "
                f"of {self.path_m * 1000:.0f} mm (does the driver take {self.hw['arm.command_type']} "
                f"on {self.hw['arm.command_topic']}?)"
            )

    # ------------------------------------------------------------ set-points out (setpoints.py)
    def start(self) -> None:
        self.streamer.start()

    def tick(self) -> None:
        self.streamer.tick()

    def hold(self, kind: str) -> None:
        self.streamer.hold(kind)

    def close(self) -> None:
        self.streamer.close()
