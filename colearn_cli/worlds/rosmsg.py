"""ROS message dictionaries (rosbridge JSON) for the arm, the hand and the glove, and the iiwa kinematics.

rosbridge carries messages as JSON objects shaped like the ROS message definitions. This module
builds and reads the few types colearn speaks (hardware_schema.py lists them by role), ROS 1 and ROS 2
spellings alike, and holds the small amount of geometry the ROS world needs: quaternions,
rotation, the KUKA LBR iiwa 7 R800 forward kinematics (for joint-state drivers).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from colearn_cli.worlds.hardware import normalise_type

Vec3 = tuple[float, float, float]
Quat = tuple[float, float, float, float]  # x, y, z, w


class MessageError(ValueError):
    """A message from the robot that does not have the fields its type promises."""


# ---------------------------------------------------------------- geometry
def quat_to_matrix(q: Sequence[float]) -> np.ndarray:
    x, y, z, w = (float(v) for v in q)
    n = math.sqrt(x * x + y * y + z * z + w * w)
    if n == 0.0 or not math.isfinite(n):
        raise MessageError(f"quaternion {tuple(q)} has no rotation")
    x, y, z, w = x / n, y / n, z / n, w / n
    return np.array(
        [
            [1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)],
            [2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)],
            [2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)],
        ]
    )


def matrix_to_quat(m: np.ndarray) -> Quat:
    tr = float(m[0, 0] + m[1, 1] + m[2, 2])
    if tr > 0:
        s = math.sqrt(tr + 1.0) * 2
        q = ((m[2, 1] - m[1, 2]) / s, (m[0, 2] - m[2, 0]) / s, (m[1, 0] - m[0, 1]) / s, 0.25 * s)
    elif m[0, 0] > m[1, 1] and m[0, 0] > m[2, 2]:
        s = math.sqrt(1.0 + m[0, 0] - m[1, 1] - m[2, 2]) * 2
        q = (0.25 * s, (m[0, 1] + m[1, 0]) / s, (m[0, 2] + m[2, 0]) / s, (m[2, 1] - m[1, 2]) / s)
    elif m[1, 1] > m[2, 2]:
        s = math.sqrt(1.0 + m[1, 1] - m[0, 0] - m[2, 2]) * 2
        q = ((m[0, 1] + m[1, 0]) / s, 0.25 * s, (m[1, 2] + m[2, 1]) / s, (m[0, 2] - m[2, 0]) / s)
    else:
        s = math.sqrt(1.0 + m[2, 2] - m[0, 0] - m[1, 1]) * 2
        q = ((m[0, 2] + m[2, 0]) / s, (m[1, 2] + m[2, 1]) / s, 0.25 * s, (m[1, 0] - m[0, 1]) / s)
    return tuple(float(v) for v in q)  # type: ignore[return-value]


def quat_angle(a: Sequence[float], b: Sequence[float]) -> float:
    """The rotation angle between two orientations, rad."""
    dot = abs(sum(float(x) * float(y) for x, y in zip(a, b)))
    return 2.0 * math.acos(min(1.0, dot))


def slerp(a: Sequence[float], b: Sequence[float], s: float) -> Quat:
    qa, qb = np.array(a, float), np.array(b, float)
    dot = float(qa @ qb)
    if dot < 0:
        qb, dot = -qb, -dot
    if dot > 0.9995:
        q = qa + s * (qb - qa)
    else:
        theta = math.acos(dot)
        q = (math.sin((1 - s) * theta) * qa + math.sin(s * theta) * qb) / math.sin(theta)
    q = q / np.linalg.norm(q)
    return tuple(float(v) for v in q)  # type: ignore[return-value]


# KUKA LBR iiwa 7 R800, standard Denavit-Hartenberg (a = 0 for every joint), metres / rad.
IIWA7_D = (0.340, 0.0, 0.400, 0.0, 0.400, 0.0)
IIWA7_ALPHA = (-math.pi / 2, math.pi / 2, math.pi / 2, -math.pi / 2, -math.pi / 2, math.pi / 2, 0.0)


def iiwa7_fk(q: Sequence[float], tool_offset_m: float = 0.126) -> tuple[np.ndarray, np.ndarray]:
    """Flange-plus-tool position and rotation in the robot base frame for 7 joint angles."""
    if len(q) != 7:
        raise MessageError(f"{len(q)} joint positions; the iiwa has 7")
    d = IIWA7_D + (tool_offset_m,)
    t = np.eye(4)
    for theta, di, alpha in zip(q, d, IIWA7_ALPHA):
        ct, st = math.cos(theta), math.sin(theta)
        ca, sa = math.cos(alpha), math.sin(alpha)
        t = t @ np.array(
            [
                [ct, -st * ca, st * sa, 0.0],
                [st, ct * ca, -ct * sa, 0.0],
                [0.0, sa, ca, di],
                [0.0, 0.0, 0.0, 1.0],
            ]
        )
    return t[:3, 3].copy(), t[:3, :3].copy()


# ---------------------------------------------------------------- stamps
def _stamp(header: dict | None) -> float | None:
    """Seconds of a header stamp (ROS 1 secs/nsecs or ROS 2 sec/nanosec); None when unset (0)."""
    if not isinstance(header, dict):
        return None
    st = header.get("stamp")
    if not isinstance(st, dict):
        return None
    sec = st.get("secs", st.get("sec", 0)) or 0
    nsec = st.get("nsecs", st.get("nanosec", 0)) or 0
    value = float(sec) + float(nsec) * 1e-9
    return value if value > 0 else None


def header_stamp(header: dict | None) -> float | None:
    """The seconds of a std_msgs/Header stamp, None when unset."""
    return _stamp(header)


def header(frame_id: str, t: float, ros2: bool, seq: int | None = None) -> dict:
    """std_msgs/Header; ROS 1 headers carry `seq` (ROS 2 ones have none)."""
    sec = int(t)
    nsec = int((t - sec) * 1e9)
    stamp = {"sec": sec, "nanosec": nsec} if ros2 else {"secs": sec, "nsecs": nsec}
    out: dict = {"stamp": stamp, "frame_id": frame_id}
    if seq is not None and not ros2:
        out = {"seq": int(seq) & 0xFFFFFFFF, **out}
    return out


def _vec(d: dict, keys: str = "xyz") -> tuple[float, ...]:
    try:
        return tuple(float(d[k]) for k in keys)
    except (KeyError, TypeError, ValueError) as exc:
        raise MessageError(f"missing or non-numeric field {exc}") from None


# ---------------------------------------------------------------- decoded states
@dataclass(frozen=True, slots=True)
class PoseReading:
    position: Vec3
    orientation: Quat
    stamp: float | None


@dataclass(frozen=True, slots=True)
class JointReading:
    positions: tuple[float, ...]
    stamp: float | None


def read_pose(msg: dict, msg_type: str) -> PoseReading:
    """geometry_msgs/PoseStamped or iiwa_msgs/CartesianPose -> position, orientation, stamp."""
    t = normalise_type(msg_type)
    if t == "iiwa_msgs/CartesianPose":
        # iiwa_msgs/CartesianPose: `geometry_msgs/PoseStamped poseStamped` (one revision names
        # it `pose`) plus the redundancy information
        inner = msg.get("poseStamped")
        if not isinstance(inner, dict):
            inner = msg.get("pose")
        msg = inner if isinstance(inner, dict) else {}
    if not isinstance(msg, dict) or not isinstance(msg.get("pose"), dict):
        raise MessageError(f"{msg_type} without a pose")
    pose = msg["pose"]
    pos = _vec(pose.get("position", {}))
    rot = _vec(pose.get("orientation", {}), "xyzw")
    return PoseReading(pos, rot, _stamp(msg.get("header")))  # type: ignore[arg-type]


def read_joints(msg: dict, msg_type: str, names: Sequence[str]) -> JointReading:
    """lbr_fri_idl/LBRState, sensor_msgs/JointState or iiwa_msgs/JointPosition -> 7 measured angles."""
    t = normalise_type(msg_type)
    if t == "lbr_fri_idl/LBRState":
        q = msg.get("measured_joint_position")
        sec, nsec = msg.get("time_stamp_sec", 0) or 0, msg.get("time_stamp_nano_sec", 0) or 0
        stamp = float(sec) + float(nsec) * 1e-9
        stamp_v: float | None = stamp if stamp > 0 else None
    elif t == "sensor_msgs/JointState":
        names_in = msg.get("name") or []
        pos = msg.get("position") or []
        if names_in and all(n in names_in for n in names):
            q = [pos[names_in.index(n)] for n in names]
        else:
            q = pos
        stamp_v = _stamp(msg.get("header"))
    elif t == "iiwa_msgs/JointPosition":
        jq = msg.get("position", {})
        q = [jq.get(f"a{i}") for i in range(1, 8)] if isinstance(jq, dict) else None
        stamp_v = _stamp(msg.get("header"))
    else:
        raise MessageError(f"{msg_type} is not a joint state type")
    try:
        values = tuple(float(x) for x in q)  # type: ignore[union-attr]
    except (TypeError, ValueError):
        raise MessageError(f"{msg_type} without 7 numeric joint positions") from None
    if len(values) != 7:
        raise MessageError(f"{msg_type} with {len(values)} joint positions; the iiwa has 7")
    return JointReading(values, stamp_v)


def read_force(
    msg: dict, msg_type: str = "geometry_msgs/WrenchStamped"
) -> tuple[float, float | None]:
    """geometry_msgs/WrenchStamped or iiwa_msgs/CartesianWrench (which holds one, `wrench`)
    -> |force| in N, stamp."""
    if normalise_type(msg_type) == "iiwa_msgs/CartesianWrench":
        inner = msg.get("wrench")
        msg = inner if isinstance(inner, dict) else {}
    w = msg.get("wrench")
    if not isinstance(w, dict):
        raise MessageError("WrenchStamped without a wrench")
    f = _vec(w.get("force", {}))
    return math.sqrt(sum(x * x for x in f)), _stamp(msg.get("header"))


def read_closure(msg: dict, joint_name: str) -> tuple[float, float | None]:
    """sensor_msgs/JointState of the qb SoftHand -> the synergy joint's closure, 0 open .. 1 closed."""
    names = msg.get("name") or []
    pos = msg.get("position") or []
    if joint_name in names:
        i = names.index(joint_name)
    elif len(pos) == 1:
        i = 0
    else:
        raise MessageError(f"JointState without the synergy joint {joint_name!r}")
    try:
        return float(pos[i]), _stamp(msg.get("header"))
    except (IndexError, TypeError, ValueError):
        raise MessageError(f"JointState position of {joint_name!r} is not a number") from None


def read_bool(msg: dict) -> bool:
    return bool(msg.get("data", False))


# ---------------------------------------------------------------- commands
def pose_command(
    msg_type: str,
    position: Sequence[float],
    orientation: Sequence[float],
    frame_id: str,
    t: float,
    seq: int | None = None,
) -> dict:
    """A Cartesian set-point as geometry_msgs/PoseStamped or iiwa_msgs/CartesianPose."""
    ros2 = "/msg/" in msg_type
    stamped = {
        "header": header(frame_id, t, ros2, seq),
        "pose": {
            "position": dict(zip("xyz", (float(v) for v in position))),
            "orientation": dict(zip("xyzw", (float(v) for v in orientation))),
        },
    }
    if normalise_type(msg_type) == "iiwa_msgs/CartesianPose":
        # redundancy status/turn -1: the controller keeps the arm configuration it has (e1 unused)
        return {"poseStamped": stamped, "redundancy": {"status": -1, "turn": -1, "e1": 0.0}}
    return stamped


def joint_command(
    msg_type: str, q: Sequence[float], frame_id: str, t: float, seq: int | None = None
) -> dict:
    """A joint set-point as lbr_fri_idl/LBRJointPositionCommand or iiwa_msgs/JointPosition."""
    values = [float(v) for v in q]
    if normalise_type(msg_type) == "lbr_fri_idl/LBRJointPositionCommand":
        return {"joint_position": values}
    return {
        "header": header(frame_id, t, False, seq),
        "position": {f"a{i + 1}": v for i, v in enumerate(values)},
    }


def hand_command(
    msg_type: str, joint_name: str, closure: float, seconds: float, ros2: bool = False
) -> dict:
    """trajectory_msgs/JointTrajectory with one point: the synergy joint to `closure` in `seconds`."""
    sec = int(seconds)
    nsec = int(round((seconds - sec) * 1e9))
    duration = (
        {"sec": sec, "nanosec": nsec}
        if ros2 or "/msg/" in msg_type
        else {"secs": sec, "nsecs": nsec}
    )
    return {
        "joint_names": [joint_name],
        "points": [
            {
                "positions": [float(closure)],
                "velocities": [],
                "accelerations": [],
                "effort": [],
                "time_from_start": duration,
            }
        ],
    }
