"""What answers in the laboratory, for `colearn doctor --world ros`: the bridge, every topic's rate, tracking, the hand.

It only listens (it commands nothing): it connects to rosbridge, asks rosapi which topics
exist, counts the messages on every topic the hardware profile reads for a few seconds, reads
the glove through the calibration and says plainly what is missing.
"""

from __future__ import annotations

import math
import threading
import time
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from colearn_cli.core.signals import Workspace
from colearn_cli.worlds import rosmsg
from colearn_cli.worlds.hardware import HardwareProfile, normalise_type


@dataclass
class TopicReport:
    role: str
    topic: str
    msg_type: str
    required: bool
    listens: bool = True  # False: a command topic, only checked for existence
    count: int = 0
    first: float | None = None
    last: float | None = None
    known: bool | None = None  # rosapi lists it (None: rosapi did not answer)
    known_type: str = ""
    subscribers: list[str] | None = None  # command topics: who listens (None: rosapi did not say)

    def rate_hz(self, seconds: float) -> float:
        if (
            self.count >= 2
            and self.first is not None
            and self.last is not None
            and self.last > self.first
        ):
            return (self.count - 1) / (self.last - self.first)
        return self.count / seconds if seconds > 0 else 0.0


@dataclass
class ProbeReport:
    bridge_url: str
    seconds: float
    bridge_ok: bool = False
    bridge_error: str = ""
    topics: list[TopicReport] = field(default_factory=list)
    tracking_frames: int = 0
    tracking_valid: int = 0
    hand_position: tuple[float, float, float] | None = None
    palm_up: bool | None = None
    in_workspace: bool | None = None
    closure: float | None = None
    natnet_errors: int = 0
    min_rate_hz: float = 0.0
    missing: list[str] = field(default_factory=list)

    @property
    def ok(self) -> bool:
        return not self.missing


def probe(hw: HardwareProfile, seconds: float = 3.0, bridge: Any = None) -> ProbeReport:
    """Listen for `seconds` and report; never raises for a missing piece, it lists it."""
    from colearn_cli.worlds.base import WorldError
    from colearn_cli.worlds.ros import RoslibpyBridge

    url = f"ws://{hw['bridge.host']}:{hw['bridge.port']}"
    report = ProbeReport(
        bridge_url=url, seconds=seconds, min_rate_hz=2.0 / float(hw["watchdog.quiet_limit_s"])
    )
    if bridge is None:
        try:
            bridge = RoslibpyBridge(
                hw["bridge.host"], int(hw["bridge.port"]), float(hw["bridge.connect_timeout_s"])
            )
        except WorldError as exc:
            report.bridge_error = str(exc)
            report.missing.append(
                f"rosbridge at {url} (start it: roslaunch rosbridge_server rosbridge_websocket.launch)"
            )
            return report
    report.bridge_ok = True
    lock = threading.Lock()
    R = np.array(hw["calibration.rotation"], float)
    t = np.array(hw["calibration.translation_m"], float)
    axis = np.array(hw["calibration.palm_axis"], float)
    ws = Workspace(tuple(hw["calibration.workspace_lo"]), tuple(hw["calibration.workspace_hi"]))

    def glove(position: Any, orientation: Any, valid: bool) -> None:
        report.tracking_frames += 1
        if (
            not valid
            or position is None
            or not all(math.isfinite(v) for v in tuple(position) + tuple(orientation))
        ):
            return
        report.tracking_valid += 1
        p = R @ np.array(position, float) + t
        n = R @ (rosmsg.quat_to_matrix(orientation) @ axis)
        report.hand_position = (float(p[0]), float(p[1]), float(p[2]))
        report.palm_up = bool(n[2] > 0)
        report.in_workspace = ws.contains(report.hand_position)

    def counter(rep: TopicReport, then: Any = None) -> Any:
        def on(msg: dict) -> None:
            now = time.monotonic()
            with lock:
                rep.count += 1
                rep.first = now if rep.first is None else rep.first
                rep.last = now
                if then is not None:
                    try:
                        then(msg)
                    except (rosmsg.MessageError, KeyError, TypeError, ValueError):
                        pass

        return on

    def on_glove_msg(msg: dict) -> None:
        p = rosmsg.read_pose(msg, hw["glove.pose_type"])
        glove(p.position, p.orientation, True)

    def on_hand(msg: dict) -> None:
        report.closure = rosmsg.read_closure(msg, hw["hand.joint_name"])[0]

    listen: list[tuple[TopicReport, Any]] = [
        (TopicReport("arm state", hw["arm.state_topic"], hw["arm.state_type"], True), None),
    ]
    if hw["arm.wrench_topic"]:
        listen.append(
            (TopicReport("arm wrench", hw["arm.wrench_topic"], hw["arm.wrench_type"], False), None)
        )
    if hw["hand.state_topic"]:
        listen.append(
            (
                TopicReport("hand state", hw["hand.state_topic"], hw["hand.state_type"], True),
                on_hand,
            )
        )
    if hw["glove.source"] == "ros":
        listen.append(
            (
                TopicReport("glove pose", hw["glove.pose_topic"], hw["glove.pose_type"], True),
                on_glove_msg,
            )
        )
    if hw["glove.grasp_topic"]:
        listen.append(
            (
                TopicReport("glove grasp", hw["glove.grasp_topic"], hw["glove.grasp_type"], False),
                None,
            )
        )
    commands = [
        TopicReport(
            "arm command", hw["arm.command_topic"], hw["arm.command_type"], True, listens=False
        ),
        TopicReport(
            "hand command", hw["hand.command_topic"], hw["hand.command_type"], True, listens=False
        ),
    ]
    refusals: list[str] = []
    bridge.on_status(
        lambda m: (
            refusals.append(str(m.get("msg", "")))
            if str(m.get("level", "")).lower() in ("error", "err")
            else None
        )
    )
    for rep, then in listen:
        bridge.subscribe(rep.topic, rep.msg_type, counter(rep, then))
    natnet_rep = None
    receiver = None
    if hw["glove.source"] == "natnet":
        from colearn_cli.worlds.natnet import NatNetReceiver, parse_version

        natnet_rep = TopicReport(
            "glove (NatNet)",
            f"udp :{hw['glove.natnet_data_port']} body {hw['glove.rigid_body_id']}",
            f"NatNet {hw['glove.natnet_version']}",
            True,
        )

        def on_sample(s: Any) -> None:
            counter(natnet_rep)({})
            with lock:
                glove(
                    s.body.position if s.body else None,
                    s.body.orientation if s.body else None,
                    bool(s.body and s.body.valid),
                )

        try:
            receiver = NatNetReceiver(
                int(hw["glove.rigid_body_id"]),
                parse_version(hw["glove.natnet_version"]),
                on_sample,
                local=hw["glove.natnet_local"],
                data_port=int(hw["glove.natnet_data_port"]),
                multicast=hw["glove.natnet_multicast"],
                server=hw["glove.natnet_server"],
                command_port=int(hw["glove.natnet_command_port"]),
            )
        except OSError as exc:
            report.missing.append(f"NatNet receiver could not open ({exc})")
    known = bridge.topics(timeout=min(2.0, max(0.5, seconds)))
    for rep in commands:  # a command nobody subscribes goes nowhere: the driver is not running
        rep.subscribers = bridge.subscribers(rep.topic, timeout=min(2.0, max(0.5, seconds)))
    time.sleep(seconds)
    if receiver is not None:
        report.natnet_errors = receiver.errors
        receiver.close()
    bridge.close()

    all_reports = [r for r, _ in listen] + ([natnet_rep] if natnet_rep else []) + commands
    if known is None:
        report.missing.append(
            "rosapi: /rosapi/topics did not answer, so no topic's type and no command's "
            "subscriber can be checked (rosapi starts with rosbridge_websocket.launch)"
        )
    for text in dict.fromkeys(refusals):
        report.missing.append(f"rosbridge refused: {text}")
    for rep in all_reports:
        if known is not None and not rep.topic.startswith("udp"):
            rep.known = rep.topic in known
            rep.known_type = known.get(rep.topic, "")
            if rep.known_type and normalise_type(rep.known_type) != normalise_type(rep.msg_type):
                report.missing.append(
                    f"{rep.role}: ROS has {rep.topic} as {rep.known_type} but the profile says "
                    f"{rep.msg_type}; allowed: {rep.known_type}"
                )
        report.topics.append(rep)
        if not rep.listens:
            if rep.subscribers == [] or (rep.subscribers is None and rep.known is False):
                report.missing.append(
                    f"{rep.role}: nobody subscribes {rep.topic}, so commands would go nowhere (is the driver running?)"
                )
            continue
        rate = rep.rate_hz(seconds)
        if rep.count == 0:
            hint = (
                ""
                if rep.known is None
                else (
                    " (ROS knows the topic, but nothing was published)"
                    if rep.known
                    else " (ROS does not know this topic)"
                )
            )
            report.missing.append(f"{rep.role}: no messages on {rep.topic} in {seconds:g} s{hint}")
        elif rep.required and rate < report.min_rate_hz:
            report.missing.append(
                f"{rep.role}: {rate:.1f} Hz on {rep.topic} is too slow for the watchdog (needs > {report.min_rate_hz:.1f} Hz)"
            )
    if report.tracking_frames and not report.tracking_valid:
        report.missing.append(
            "glove: frames arrive but the rigid body is never tracked (occluded, or the wrong rigid body id)"
        )
    if report.natnet_errors:
        report.missing.append(
            f"NatNet: {report.natnet_errors} packets did not parse as version {hw['glove.natnet_version']} (check glove.natnet_version)"
        )
    return report


def format_report(r: ProbeReport) -> list[str]:
    """The report as the lines `colearn doctor` prints."""
    lines = [
        f"bridge   {r.bridge_url}: "
        + ("connected" if r.bridge_ok else f"NOT reachable ({r.bridge_error})")
    ]
    for rep in r.topics:
        known = (
            ""
            if rep.known is None
            else (
                "  [known to ROS" + (f" as {rep.known_type}" if rep.known_type else "") + "]"
                if rep.known
                else "  [not known to ROS]"
            )
        )
        if rep.listens:
            lines.append(
                f"{rep.role:<14} {rep.topic:<58} {rep.rate_hz(r.seconds):7.1f} Hz  {rep.count:5d} msgs{known}"
            )
        else:
            who = (
                ""
                if rep.subscribers is None
                else (
                    f"  subscribed by {', '.join(rep.subscribers)}"
                    if rep.subscribers
                    else "  NO subscriber"
                )
            )
            lines.append(f"{rep.role:<14} {rep.topic:<58} (command topic){who}{known}")
    if r.tracking_frames:
        share = r.tracking_valid / r.tracking_frames
        lines.append(f"tracking {r.tracking_valid}/{r.tracking_frames} frames valid ({share:.0%})")
    if r.hand_position is not None:
        p = ", ".join(f"{x:.3f}" for x in r.hand_position)
        lines.append(
            f"glove    at ({p}) m in the robot base frame, "
            f"{'inside' if r.in_workspace else 'outside'} the workspace, palm {'up' if r.palm_up else 'down'}"
        )
    if r.closure is not None:
        lines.append(f"hand     closure {r.closure:.2f} (1 closed, 0 open)")
    if r.missing:
        lines.append("MISSING:")
        lines.extend(f"  - {m}" for m in r.missing)
    else:
        lines.append("ready: every stream answers fast enough for the watchdog")
    return lines
