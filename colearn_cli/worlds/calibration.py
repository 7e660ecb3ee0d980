"""Calibration of the glove against the robot: the tracker-to-base transform, the workspace box, the palm axis.

Pure geometry over recorded samples (what `colearn calibrate` records from live tracking), and
`GloveFeed`, which reads the glove (and, for the transform, the robot's tool position) live from
the bridge or from NatNet without starting the robot world.
"""

from __future__ import annotations

import math
import threading
import time
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np
import numpy.typing as npt

from colearn_cli.worlds import rosmsg
from colearn_cli.worlds.hardware import JOINT_STATE_TYPES, HardwareProfile, normalise_type


class CalibrationError(ValueError):
    """The recorded samples cannot give a calibration (too few, degenerate)."""


def fit_transform(
    tracker: npt.ArrayLike, base: npt.ArrayLike
) -> tuple[np.ndarray, np.ndarray, float]:
    """The rotation R and translation t with base ~ R @ tracker + t (Kabsch), and the RMS error in m."""
    a = np.asarray(tracker, float)
    b = np.asarray(base, float)
    if a.shape != b.shape or a.ndim != 2 or a.shape[1] != 3:
        raise CalibrationError("tracker and robot points must be matching lists of 3-D points")
    if len(a) < 3:
        raise CalibrationError(
            f"{len(a)} point pairs; the transform needs at least 3, not on one line"
        )
    ca, cb = a.mean(axis=0), b.mean(axis=0)
    h = (a - ca).T @ (b - cb)
    if np.linalg.matrix_rank(a - ca, tol=1e-3) < 2:
        raise CalibrationError("the points lie on one line (or one spot); spread them out")
    u, _, vt = np.linalg.svd(h)
    d = np.sign(np.linalg.det(vt.T @ u.T))
    r = vt.T @ np.diag([1.0, 1.0, d]) @ u.T
    t = cb - r @ ca
    rms = float(np.sqrt(np.mean(np.sum((a @ r.T + t - b) ** 2, axis=1))))
    return r, t, rms


def workspace_box(points: npt.ArrayLike, margin_m: float = 0.0) -> tuple[list[float], list[float]]:
    """The axis-aligned box around the swept positions (base frame), grown by `margin_m`."""
    p = np.asarray(points, float)
    if p.ndim != 2 or len(p) < 2:
        raise CalibrationError(f"{len(p)} tracked positions; sweep the glove through the workspace")
    lo, hi = p.min(axis=0) - margin_m, p.max(axis=0) + margin_m
    if np.any(hi - lo < 0.02):
        raise CalibrationError(
            "the sweep spans less than 2 cm on some axis ("
            + ", ".join(f"{k} {v:.3f} m" for k, v in zip("xyz", hi - lo))
            + "); move the glove through the whole box"
        )
    return [round(float(x), 4) for x in lo], [round(float(x), 4) for x in hi]


def palm_axis(orientations_up: Sequence[Sequence[float]], rotation: np.ndarray) -> list[float]:
    """The palm normal in the glove's own frame, from orientations held palm up (tracker frame).

    With the palm up the normal is the base frame's +z; in the glove's frame it is therefore
    Rq^T R^T z for each orientation q (averaged, normalised).
    """
    if not orientations_up:
        raise CalibrationError("no tracked orientation while the palm was up")
    up_in_tracker = np.asarray(rotation, float).T @ np.array([0.0, 0.0, 1.0])
    axes = [rosmsg.quat_to_matrix(q).T @ up_in_tracker for q in orientations_up]
    mean = np.mean(axes, axis=0)
    n = float(np.linalg.norm(mean))
    if n < 0.5:
        raise CalibrationError("the palm-up orientations disagree; hold the hand still, palm up")
    return [round(float(x), 4) for x in mean / n]


def palm_angle_deg(
    orientation: Sequence[float], axis: Sequence[float], rotation: np.ndarray, up: bool
) -> float:
    """How far (degrees) the palm normal of one orientation is from straight up (or down)."""
    n = np.asarray(rotation, float) @ (rosmsg.quat_to_matrix(orientation) @ np.asarray(axis, float))
    target = 1.0 if up else -1.0
    return math.degrees(
        math.acos(max(-1.0, min(1.0, float(n[2]) * target / float(np.linalg.norm(n)))))
    )


@dataclass(frozen=True, slots=True)
class GloveSample:
    t: float
    position: tuple[float, float, float] | None  # tracker frame; None when not tracked
    orientation: tuple[float, float, float, float] | None
    valid: bool


class GloveFeed:
    """Live glove samples (and the robot tool position, for the transform) without a RosWorld."""

    def __init__(self, hw: HardwareProfile, bridge: Any = None, need_robot: bool = False) -> None:
        self.hw = hw
        self.lock = threading.Lock()
        self.latest: GloveSample | None = None
        self.robot_position: np.ndarray | None = None
        self._recording: list[GloveSample] | None = None
        self._natnet = None
        self.bridge = bridge
        if bridge is None and (hw["glove.source"] == "ros" or need_robot):
            from colearn_cli.worlds.ros import RoslibpyBridge  # noqa: PLC0415

            self.bridge = RoslibpyBridge(
                hw["bridge.host"], int(hw["bridge.port"]), float(hw["bridge.connect_timeout_s"])
            )
        if hw["glove.source"] == "ros":
            self.bridge.subscribe(hw["glove.pose_topic"], hw["glove.pose_type"], self._on_pose)
        else:
            from colearn_cli.worlds.natnet import NatNetReceiver, parse_version  # noqa: PLC0415

            self._natnet = NatNetReceiver(
                int(hw["glove.rigid_body_id"]),
                parse_version(hw["glove.natnet_version"]),
                self._on_natnet,
                local=hw["glove.natnet_local"],
                data_port=int(hw["glove.natnet_data_port"]),
                multicast=hw["glove.natnet_multicast"],
                server=hw["glove.natnet_server"],
                command_port=int(hw["glove.natnet_command_port"]),
            )
        if need_robot:
            self.bridge.subscribe(hw["arm.state_topic"], hw["arm.state_type"], self._on_arm)

    @property
    def natnet_address(self) -> tuple[str, int] | None:
        return None if self._natnet is None else self._natnet.address

    def _add(self, s: GloveSample) -> None:
        with self.lock:
            self.latest = s
            if self._recording is not None:
                self._recording.append(s)

    def _on_pose(self, msg: dict) -> None:
        try:
            p = rosmsg.read_pose(msg, self.hw["glove.pose_type"])
        except rosmsg.MessageError:
            return
        ok = all(math.isfinite(v) for v in p.position + p.orientation)
        self._add(
            GloveSample(
                time.monotonic(), p.position if ok else None, p.orientation if ok else None, ok
            )
        )

    def _on_natnet(self, sample: Any) -> None:
        b = sample.body
        if b is None or not b.valid:
            self._add(GloveSample(sample.received, None, None, False))
        else:
            self._add(GloveSample(sample.received, b.position, b.orientation, True))

    def _on_arm(self, msg: dict) -> None:
        try:
            if normalise_type(self.hw["arm.state_type"]) in JOINT_STATE_TYPES:
                r = rosmsg.read_joints(msg, self.hw["arm.state_type"], self.hw["arm.joint_names"])
                pos = rosmsg.iiwa7_fk(r.positions, self.hw["arm.tool_offset_m"])[0]
            else:
                pos = np.array(rosmsg.read_pose(msg, self.hw["arm.state_type"]).position)
        except rosmsg.MessageError:
            return
        with self.lock:
            self.robot_position = pos

    def record(self, seconds: float) -> list[GloveSample]:
        """Every sample of the next `seconds`."""
        self.start_recording()
        time.sleep(seconds)
        return self.stop_recording()

    def start_recording(self) -> None:
        with self.lock:
            self._recording = []

    def stop_recording(self) -> list[GloveSample]:
        with self.lock:
            out, self._recording = self._recording or [], None
        return out

    def wait_valid(self, timeout: float) -> bool:
        deadline = time.monotonic() + timeout
        while time.monotonic() < deadline:
            with self.lock:
                s = self.latest
            if s is not None and s.valid and time.monotonic() - s.t < 0.5:
                return True
            time.sleep(0.02)
        return False

    def close(self) -> None:
        if self._natnet is not None:
            self._natnet.close()
        if self.bridge is not None:
            self.bridge.close()


def to_base(
    hw: HardwareProfile,
    position: Sequence[float],
    rotation: np.ndarray | None = None,
    translation: np.ndarray | None = None,
) -> np.ndarray:
    r = np.array(hw["calibration.rotation"], float) if rotation is None else rotation
    t = np.array(hw["calibration.translation_m"], float) if translation is None else translation
    return r @ np.asarray(position, float) + t
