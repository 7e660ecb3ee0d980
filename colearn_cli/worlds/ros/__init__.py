"""The real robot world over rosbridge, in parts: the bridge, the arm, hand and glove adapters,
the actions, the watchdog's stops, the episode's inferred outcome, and the world that composes
them (world.py). The names the rest of colearn uses are here."""

from colearn_cli.worlds.ros.arm import ARRIVED_M, ARRIVED_RAD, SETTLE_S
from colearn_cli.worlds.ros.bridge import Bridge, Publish, RoslibpyBridge
from colearn_cli.worlds.ros.client import RosWorldClient, make_ros_world
from colearn_cli.worlds.ros.motion import Motion, Pacer, cartesian_motion, joint_motion
from colearn_cli.worlds.ros.outcome import DROP, MARKS, SUCCESS, EpisodeOutcome
from colearn_cli.worlds.ros.task import ImmediateTask, TaskSource
from colearn_cli.worlds.ros.world import RosWorld, protocol_overrides

__all__ = [
    "ARRIVED_M",
    "ARRIVED_RAD",
    "DROP",
    "MARKS",
    "SETTLE_S",
    "SUCCESS",
    "Bridge",
    "EpisodeOutcome",
    "ImmediateTask",
    "Motion",
    "Pacer",
    "Publish",
    "RosWorld",
    "RosWorldClient",
    "RoslibpyBridge",
    "TaskSource",
    "cartesian_motion",
    "joint_motion",
    "make_ros_world",
    "protocol_overrides",
]
