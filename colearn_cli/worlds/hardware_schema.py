"""The hardware profile's schema: every key of a laboratory's profile, by section, with its kind,
default (the iiwa_stack ROS 1 laboratory) and range; and the message types each role accepts.

worlds/hardware.py loads protocols/hardware/*.toml against `SCHEMA` and reports a wrong key in
one line (file, key, `Key.allowed`).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

# Message types the ROS world can encode/decode, by role. ROS 2 spells them pkg/msg/Type; both
# spellings are accepted (see normalise_type).
POSE_TYPES = ("geometry_msgs/PoseStamped", "iiwa_msgs/CartesianPose")
JOINT_COMMAND_TYPES = ("iiwa_msgs/JointPosition", "lbr_fri_idl/LBRJointPositionCommand")
JOINT_STATE_TYPES = ("lbr_fri_idl/LBRState", "sensor_msgs/JointState", "iiwa_msgs/JointPosition")
ARM_COMMAND_TYPES = POSE_TYPES + JOINT_COMMAND_TYPES
ARM_STATE_TYPES = POSE_TYPES + JOINT_STATE_TYPES
WRENCH_TYPES = ("geometry_msgs/WrenchStamped", "iiwa_msgs/CartesianWrench")
HAND_COMMAND_TYPES = ("trajectory_msgs/JointTrajectory",)
HAND_STATE_TYPES = ("sensor_msgs/JointState",)
GLOVE_POSE_TYPES = ("geometry_msgs/PoseStamped",)
GRASP_TYPES = ("std_msgs/Bool",)


def normalise_type(msg_type: str) -> str:
    """`geometry_msgs/msg/PoseStamped` (ROS 2) and `geometry_msgs/PoseStamped` (ROS 1) are one type."""
    parts = msg_type.split("/")
    if len(parts) == 3 and parts[1] == "msg":
        return f"{parts[0]}/{parts[2]}"
    return msg_type


@dataclass(frozen=True)
class Key:
    """What one profile key may hold."""

    section: str
    kind: str  # str, int, float, bool, vec3, quat, mat3, joints (7 numbers or empty), names
    default: Any
    doc: str
    lo: float | None = None
    hi: float | None = None
    choices: tuple[str, ...] | None = None
    types: tuple[str, ...] | None = None  # allowed ROS message types (normalised)
    optional: bool = False  # an empty string / list means "not used"

    def allowed(self) -> str:
        if self.types:
            return (
                "one of "
                + ", ".join(self.types)
                + (" (or empty: not used)" if self.optional else "")
            )
        if self.choices:
            return "one of " + ", ".join(self.choices)
        if self.kind == "bool":
            return "true or false"
        if self.kind == "vec3":
            return "a list of 3 numbers"
        if self.kind == "quat":
            return "a unit quaternion [x, y, z, w]"
        if self.kind == "mat3":
            return "a 3x3 rotation matrix (rows), orthonormal with determinant 1"
        if self.kind == "joints":
            return "a list of 7 joint angles in rad" + (
                " (or empty: not used)" if self.optional else ""
            )
        if self.kind == "names":
            return "a list of joint names"
        if self.kind == "str":
            return "a text" + (" (or empty: not used)" if self.optional else "")
        kind = "an integer" if self.kind == "int" else "a number"
        lo = "" if self.lo is None else f"{self.lo:g} <= "
        hi = "" if self.hi is None else f" <= {self.hi:g}"
        return f"{kind}, {lo}value{hi}" if (lo or hi) else kind


def _k(section: str, kind: str, default: Any, doc: str, **kw: Any) -> Key:
    return Key(section, kind, default, doc, **kw)


_I3 = [[1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]]

#: every hardware key, by section; the defaults are the iiwa_stack (ROS 1) laboratory
SCHEMA: dict[str, Key] = {
    # where rosbridge listens
    "bridge.host": _k("bridge", "str", "127.0.0.1", "rosbridge host"),
    "bridge.port": _k("bridge", "int", 9090, "rosbridge websocket port", lo=1, hi=65535),
    "bridge.connect_timeout_s": _k(
        "bridge", "float", 5.0, "give up connecting after", lo=0.1, hi=120
    ),
    "bridge.action_topic": _k(
        "bridge",
        "str",
        "/colearn/action",
        "colearn announces each action it starts here (std_msgs/String, for rosbag records)",
        optional=True,
    ),
    "bridge.lock_topic": _k(
        "bridge",
        "str",
        "/colearn/lock",
        "the robot lock: the commanding colearn claims the robot here (std_msgs/String) and a "
        "second one is refused (empty: no lock)",
        optional=True,
    ),
    # the arm
    "arm.driver": _k(
        "arm",
        "str",
        "iiwa_stack",
        "the ROS driver",
        choices=("iiwa_stack", "lbr_fri_ros2", "other"),
    ),
    "arm.command_topic": _k("arm", "str", "/iiwa/command/CartesianPose", "where set-points go"),
    "arm.command_type": _k(
        "arm", "str", "geometry_msgs/PoseStamped", "set-point message type", types=ARM_COMMAND_TYPES
    ),
    "arm.state_topic": _k("arm", "str", "/iiwa/state/CartesianPose", "the measured arm state"),
    "arm.state_type": _k(
        "arm", "str", "geometry_msgs/PoseStamped", "arm state message type", types=ARM_STATE_TYPES
    ),
    "arm.wrench_topic": _k(
        "arm", "str", "/iiwa/state/CartesianWrench", "end-effector wrench", optional=True
    ),
    "arm.wrench_type": _k(
        "arm", "str", "geometry_msgs/WrenchStamped", "wrench message type", types=WRENCH_TYPES
    ),
    "arm.joint_names": _k(
        "arm", "names", [f"iiwa_joint_{i}" for i in range(1, 8)], "joint order for JointState"
    ),
    "arm.frame_id": _k("arm", "str", "iiwa_link_0", "the robot base frame of the set-points"),
    "arm.tool_offset_m": _k(
        "arm",
        "float",
        0.126,
        "flange to tool centre along the flange z (forward kinematics)",
        lo=0,
        hi=1,
    ),
    "arm.command_rate_hz": _k(
        "arm", "float", 50.0, "how often interpolated set-points are sent", lo=1, hi=1000
    ),
    "arm.setpoint_ttl_s": _k(
        "arm",
        "float",
        0.2,
        "a set-point not on the wire this long after it was made is dropped; a driver-side check "
        "drops one whose header stamp is older than this",
        lo=0.005,
        hi=2,
    ),
    # the qb SoftHand (synergy controller)
    "hand.command_topic": _k(
        "hand",
        "str",
        "/qbhand1/control/qbhand1_synergy_trajectory_controller/command",
        "closure trajectory",
    ),
    "hand.command_type": _k(
        "hand",
        "str",
        "trajectory_msgs/JointTrajectory",
        "closure command type",
        types=HAND_COMMAND_TYPES,
    ),
    "hand.joint_name": _k(
        "hand", "str", "qbhand1_synergy_joint", "the synergy joint, 0 open .. 1 closed"
    ),
    "hand.state_topic": _k(
        "hand", "str", "/qbhand1/joint_states", "the measured closure", optional=True
    ),
    "hand.state_type": _k(
        "hand", "str", "sensor_msgs/JointState", "hand state type", types=HAND_STATE_TYPES
    ),
    # the glove
    "glove.source": _k(
        "glove", "str", "ros", "where the glove pose comes from", choices=("ros", "natnet")
    ),
    "glove.pose_topic": _k(
        "glove", "str", "/mocap_node/glove/pose", "mocap_optitrack / vrpn_client_ros pose"
    ),
    "glove.pose_type": _k(
        "glove", "str", "geometry_msgs/PoseStamped", "glove pose type", types=GLOVE_POSE_TYPES
    ),
    "glove.grasp_topic": _k(
        "glove", "str", "", "the glove's own grasp signal, if it has one", optional=True
    ),
    "glove.grasp_type": _k(
        "glove", "str", "std_msgs/Bool", "grasp message type", types=GRASP_TYPES
    ),
    "glove.natnet_server": _k(
        "glove", "str", "127.0.0.1", "Motive's address (unicast: where NAT_CONNECT goes)"
    ),
    "glove.natnet_multicast": _k(
        "glove", "str", "239.255.42.99", "multicast group (empty: unicast)", optional=True
    ),
    "glove.natnet_local": _k("glove", "str", "0.0.0.0", "local interface address to receive on"),
    "glove.natnet_data_port": _k("glove", "int", 1511, "NatNet data port", lo=0, hi=65535),
    "glove.natnet_command_port": _k("glove", "int", 1510, "NatNet command port", lo=0, hi=65535),
    "glove.natnet_version": _k(
        "glove",
        "str",
        "3.1",
        "NatNet protocol version Motive streams",
        choices=("2.6", "2.7", "2.8", "2.9", "2.10", "2.11", "3.0", "3.1", "4.0", "4.1"),
    ),
    "glove.rigid_body_id": _k(
        "glove", "int", 1, "streaming id of the glove's rigid body", lo=0, hi=2**31 - 1
    ),
    # calibration (written by `colearn calibrate`)
    "calibration.rotation": _k(
        "calibration", "mat3", _I3, "tracker frame -> robot base frame, rotation"
    ),
    "calibration.translation_m": _k(
        "calibration", "vec3", [0.0, 0.0, 0.0], "tracker frame -> robot base frame, translation"
    ),
    "calibration.palm_axis": _k(
        "calibration", "vec3", [0.0, 0.0, -1.0], "the palm normal in the glove's body frame"
    ),
    "calibration.workspace_lo": _k(
        "calibration", "vec3", [0.35, -0.35, 0.55], "workspace box, lower corner, robot base frame"
    ),
    "calibration.workspace_hi": _k(
        "calibration", "vec3", [0.85, 0.35, 1.15], "workspace box, upper corner, robot base frame"
    ),
    "calibration.grasp_radius_m": _k(
        "calibration",
        "float",
        0.16,
        "glove this close to the robot hand is at the object (a palm held up to catch waits 14 cm below)",
        lo=0.01,
        hi=1,
    ),
    "calibration.take_away_m": _k(
        "calibration",
        "float",
        0.12,
        "a grasping glove this far from the open hand has taken the object",
        lo=0.01,
        hi=1,
    ),
    # the predetermined motions (robot base frame; quaternions x, y, z, w). The defaults are the
    # PyBullet world's (tests/worlds/test_ros_hardware.py keeps them equal): tool frame z out of
    # the flange towards the human, y the SoftHand's palm normal.
    "poses.home_position": _k("poses", "vec3", [0.35, -0.25, 0.75], "home, holding the object"),
    "poses.home_orientation": _k(
        "poses", "quat", [0.0, 0.7071068, 0.0, 0.7071068], "home and en route: palm sideways"
    ),
    "poses.handover_position": _k(
        "poses", "vec3", [0.60, 0.0, 0.92], "the handover point when no hand is in the workspace"
    ),
    "poses.drop_orientation": _k("poses", "quat", [-0.5, 0.5, -0.5, 0.5], "robot palm down (drop)"),
    "poses.serve_orientation": _k("poses", "quat", [0.5, 0.5, 0.5, 0.5], "robot palm up (serve)"),
    "poses.en_route": _k(
        "poses",
        "float",
        0.6,
        "go_to_human goes this fraction of the way; drop / serve arrive",
        lo=0.0,
        hi=1.0,
    ),
    "poses.follow_hand": _k(
        "poses",
        "bool",
        True,
        "hand over above the tracked hand when it is in the workspace (Cartesian commands only)",
    ),
    "poses.catch_above_m": _k(
        "poses", "float", 0.14, "the object this far above a hand in the workspace", lo=0.0, hi=0.5
    ),
    "poses.reach_lo": _k(
        "poses",
        "vec3",
        [0.50, -0.25, 0.85],
        "handover targets are clamped into this box, lower corner",
    ),
    "poses.reach_hi": _k(
        "poses",
        "vec3",
        [0.70, 0.25, 0.98],
        "handover targets are clamped into this box, upper corner",
    ),
    "poses.home_joints": _k(
        "poses", "joints", [], "home, joint space (joint commands only)", optional=True
    ),
    "poses.handover_joints": _k(
        "poses", "joints", [], "at the handover point, palm sideways, joint space", optional=True
    ),
    "poses.drop_joints": _k(
        "poses", "joints", [], "drop at the handover point, joint space", optional=True
    ),
    "poses.serve_joints": _k(
        "poses", "joints", [], "serve at the handover point, joint space", optional=True
    ),
    # limits colearn never exceeds (the controller's own limits stay in charge)
    "limits.max_speed_m_s": _k(
        "limits", "float", 0.25, "end-effector speed of the set-points", lo=0.001, hi=1.0
    ),
    "limits.max_angular_speed_rad_s": _k(
        "limits", "float", 0.8, "end-effector rotation speed", lo=0.001, hi=3.0
    ),
    "limits.max_joint_speed_rad_s": _k(
        "limits", "float", 0.6, "joint speed of the set-points", lo=0.001, hi=2.0
    ),
    "limits.speed_window_s": _k(
        "limits",
        "float",
        0.1,
        "the set-points move no faster than the speed limits over any window this long",
        lo=0.01,
        hi=2,
    ),
    "limits.closure_s": _k(
        "limits", "float", 0.6, "the hand's fastest full open/close", lo=0.05, hi=10
    ),
    # the watchdog
    "watchdog.quiet_limit_s": _k(
        "watchdog", "float", 0.3, "a stream quiet for longer trips the watchdog", lo=0.02, hi=5
    ),
    "watchdog.pause_after_s": _k(
        "watchdog",
        "float",
        0.1,
        "a stream this long without a fresh message pauses the set-points (below quiet_limit_s)",
        lo=0.005,
        hi=5,
    ),
    "watchdog.follow_within_s": _k(
        "watchdog",
        "float",
        1.0,
        "an arm whose state does not confirm its last set-point this long after it went out has "
        "not followed (a fault: the driver takes no commands)",
        lo=0.1,
        hi=30,
    ),
    "watchdog.stop_within_s": _k(
        "watchdog", "float", 0.05, "the stop is commanded within this after a trip", lo=0.005, hi=1
    ),
    "watchdog.sensor_rate_hz": _k(
        "watchdog", "float", 100.0, "how often the watchdog and advance() look", lo=10, hi=2000
    ),
    "watchdog.max_hand_jump_m": _k(
        "watchdog",
        "float",
        0.25,
        "glove moving further between two frames is a jump",
        lo=0.01,
        hi=5,
    ),
    "watchdog.max_ee_jump_m": _k(
        "watchdog",
        "float",
        0.05,
        "end effector moving further between two states is a jump",
        lo=0.001,
        hi=1,
    ),
    "watchdog.tracking_invalid_trips": _k(
        "watchdog", "bool", True, "invalid tracking for longer than the limit trips"
    ),
    # how the outcome is judged
    "outcome.mode": _k(
        "outcome",
        "str",
        "inferred",
        "inferred: from closure and glove; operator: only the experimenter's mark",
        choices=("inferred", "operator"),
    ),
    "outcome.fall_s": _k(
        "outcome",
        "float",
        0.5,
        "released with no hand at the object: on the floor after",
        lo=0.05,
        hi=5,
    ),
}

SECTIONS = tuple(dict.fromkeys(k.section for k in SCHEMA.values()))
