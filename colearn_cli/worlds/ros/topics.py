"""Which topic goes to which adapter: the ROS world's subscriptions and publishers on the bridge."""

from __future__ import annotations

from typing import Any

from colearn_cli.worlds.base import WorldError
from colearn_cli.worlds.hardware import HardwareProfile, normalise_type
from colearn_cli.worlds.ros.arm import Arm
from colearn_cli.worlds.ros.bridge import Bridge, Publish
from colearn_cli.worlds.ros.glove import Glove
from colearn_cli.worlds.ros.hand import Hand


def connect_topics(
    b: Bridge, hw: HardwareProfile, arm: Arm, hand: Hand, glove: Glove, natnet_receiver: Any
) -> tuple[Publish | None, Any]:
    """Advertise the command topics, subscribe the state topics; returns the action announcer
    (None without bridge.action_topic) and the NatNet receiver (None for a ROS glove)."""
    # one second of set-points: a publisher queue of 1 drops one whenever two meet (a double step)
    arm.publish = b.publisher(
        hw["arm.command_topic"], hw["arm.command_type"], queue_size=max(10, int(arm.rate_hz))
    )
    hand.publish = b.publisher(hw["hand.command_topic"], hw["hand.command_type"])
    string_type = "std_msgs/msg/String" if "/msg/" in hw["arm.state_type"] else "std_msgs/String"
    announce = (
        b.publisher(hw["bridge.action_topic"], string_type) if hw["bridge.action_topic"] else None
    )
    b.subscribe(hw["arm.state_topic"], hw["arm.state_type"], arm.on_state)
    if hw["arm.wrench_topic"]:
        b.subscribe(hw["arm.wrench_topic"], hw["arm.wrench_type"], arm.on_wrench)
    if hw["hand.state_topic"]:
        b.subscribe(hw["hand.state_topic"], hw["hand.state_type"], hand.on_state)
    if hw["glove.grasp_topic"]:
        b.subscribe(hw["glove.grasp_topic"], hw["glove.grasp_type"], glove.on_grasp)
    natnet = None
    if hw["glove.source"] == "ros":
        b.subscribe(hw["glove.pose_topic"], hw["glove.pose_type"], glove.on_msg)
    else:
        natnet = natnet_receiver if natnet_receiver is not None else glove.open_natnet()
    return announce, natnet


def typed_topics(hw: HardwareProfile) -> list[tuple[str, str, str]]:
    """(role, topic, the profile key of its type) of every ROS topic the profile uses."""
    out = [
        ("arm command", hw["arm.command_topic"], "arm.command_type"),
        ("arm state", hw["arm.state_topic"], "arm.state_type"),
        ("hand command", hw["hand.command_topic"], "hand.command_type"),
    ]
    if hw["arm.wrench_topic"]:
        out.append(("arm wrench", hw["arm.wrench_topic"], "arm.wrench_type"))
    if hw["hand.state_topic"]:
        out.append(("hand state", hw["hand.state_topic"], "hand.state_type"))
    if hw["glove.source"] == "ros":
        out.append(("glove pose", hw["glove.pose_topic"], "glove.pose_type"))
    if hw["glove.grasp_topic"]:
        out.append(("glove grasp", hw["glove.grasp_topic"], "glove.grasp_type"))
    return out


def topic_roles(hw: HardwareProfile) -> list[tuple[str, str]]:
    roles = [(role, topic) for role, topic, _ in typed_topics(hw)]
    if hw["bridge.action_topic"]:
        roles.append(("action", hw["bridge.action_topic"]))
    return roles


def refusal(m: dict, hw: HardwareProfile) -> str | None:
    """The cause to stop on when a rosbridge status message refuses one of the profile's topics
    (an error-level status naming it); None for any other status."""
    if str(m.get("level", "")).lower() not in ("error", "err"):
        return None
    text = f"{m.get('id', '')} {m.get('msg', '')}"
    for role, topic in topic_roles(hw):
        if topic and topic in text:
            return f"rosbridge refused the {role} topic {topic}: {m.get('msg', '')}"
    return None


def check_types(b: Bridge, hw: HardwareProfile) -> None:
    """Every profile topic that ROS knows must have the profile's type (as rosapi lists it)."""
    known = b.topics(timeout=2.0) or {}
    for role, topic, key in typed_topics(hw):
        have = known.get(topic, "")
        if have and normalise_type(have) != normalise_type(hw[key]):
            raise WorldError(
                f"{role} {topic} is {have} in ROS but the profile says {hw[key]} ({key}); "
                f"allowed: {have} (colearn doctor compares every topic)"
            )


def preflight(robot_lock: Any, b: Bridge, hw: HardwareProfile) -> None:
    """Before the first motion: no other colearn holds the robot, and every type is right."""
    refused = robot_lock.refusal()
    if refused is not None:
        raise WorldError(refused)
    check_types(b, hw)
