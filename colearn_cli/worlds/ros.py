"""The real robot world: KUKA iiwa and qb SoftHand through rosbridge (roslibpy), the glove over ROS or NatNet.

`RosWorld` makes colearn the "main script" of the thesis' laboratory: it streams the
predetermined motions of the seven actions as speed-limited set-points, reads the arm pose and
wrench for `displaced`, commands and reads the hand closure, and turns the glove's pose into
the hand position and palm normal in the robot base frame with the calibration transform.
A watchdog (watchdog.py) stops the arm when a stream goes quiet, stale, NaN or jumps, and the
world then raises WorldError(cause) so that the episode is aborted; it never restarts motion
by itself. A study tool is not a safety system: the controller's limits and e-stop stay in charge.

Object contacts cannot be sensed on the real robot; they are inferred from the hand closure and
the glove (see `_contacts`), and the experimenter can mark the outcome with `operator_mark`.
roslibpy is imported only when a real bridge is opened.
"""

from __future__ import annotations

import json
import math
import threading
import time
from abc import ABC, abstractmethod
from collections import deque
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any
from typing import Protocol as TypingProtocol

import numpy as np

from colearn_cli.core import spaces
from colearn_cli.core.humans import AT_HUMAN, HOME, MOVING
from colearn_cli.core.signals import (
    FLOOR,
    HUMAN_HAND,
    ROBOT_HAND,
    RUNNING,
    DetectRules,
    Signals,
    TaskStatus,
    Workspace,
)
from colearn_cli.worlds import rosmsg
from colearn_cli.worlds.base import Until, World, WorldError
from colearn_cli.worlds.hardware import (
    JOINT_STATE_TYPES,
    HardwareProfile,
    joint_command,
    load_hardware,
    normalise_type,
)
from colearn_cli.worlds.watchdog import HAND, ROBOT, TRACKING, Guard, Trip, Watchdog

#: a motion is done when the arm is this close to its last set-point ...
ARRIVED_M = 0.005
ARRIVED_RAD = 0.03  # and turned to within this of its last orientation
#: ... or this long after the last set-point went out
SETTLE_S = 0.3

SUCCESS = "success"
DROP = "drop"
MARKS = (SUCCESS, DROP)


# ---------------------------------------------------------------- the bridge
class Publish(TypingProtocol):
    def __call__(self, msg: dict, valid: Callable[[], bool] | None = None) -> None: ...


class Bridge(ABC):
    """The few rosbridge operations the world uses; roslibpy in the field, fakes in tests."""

    @property
    @abstractmethod
    def connected(self) -> bool: ...

    @abstractmethod
    def subscribe(self, topic: str, msg_type: str, callback: Callable[[dict], None]) -> None: ...

    @abstractmethod
    def publisher(self, topic: str, msg_type: str, queue_size: int = 10) -> Publish:
        """A function that publishes one message. Its `valid` argument, when given, is asked
        just before the message is written to the socket: False drops it (a stop came, or it
        is older than its time-to-live)."""

    @abstractmethod
    def on_close(self, callback: Callable[[], None]) -> None: ...

    def topics(self, timeout: float = 2.0) -> dict[str, str] | None:
        """Topic name -> type as rosapi lists them; None when rosapi does not answer."""
        return None

    def subscribers(self, topic: str, timeout: float = 2.0) -> list[str] | None:
        """The nodes subscribed to a topic as rosapi lists them; None when rosapi does not answer."""
        return None

    @abstractmethod
    def close(self) -> None: ...


class RoslibpyBridge(Bridge):
    """rosbridge v2 over a websocket through roslibpy (Twisted transport, its own thread)."""

    def __init__(self, host: str, port: int, timeout: float = 5.0) -> None:
        try:
            import roslibpy  # noqa: PLC0415 - heavy and optional: only the real world needs it
        except ImportError as exc:  # pragma: no cover - roslibpy is a dependency
            raise WorldError(f"roslibpy is not installed ({exc}); pip install roslibpy") from None
        self._roslibpy = roslibpy
        self.url = f"ws://{host}:{port}"
        self.ros = roslibpy.Ros(host=host, port=port)
        self._topics: list[Any] = []
        self._closed = False
        self.dropped = 0  # messages not written: stale, behind a stop, or behind a full socket
        try:
            self.ros.run(timeout=timeout)
        except Exception:  # roslibpy raises its own timeout error, or a Twisted failure
            self._stop_trying()
            raise WorldError(
                f"rosbridge at {self.url} did not answer within {timeout:g} s"
            ) from None

    @property
    def connected(self) -> bool:
        return bool(self.ros.is_connected) and not self._closed

    def subscribe(self, topic: str, msg_type: str, callback: Callable[[dict], None]) -> None:
        t = self._roslibpy.Topic(self.ros, topic, msg_type, queue_length=1)
        t.subscribe(lambda msg: callback(dict(msg)))
        self._topics.append(t)

    def publisher(self, topic: str, msg_type: str, queue_size: int = 10) -> Publish:
        t = self._roslibpy.Topic(self.ros, topic, msg_type, queue_size=queue_size)
        t.advertise()
        self._topics.append(t)
        bridge = self

        def publish(msg: dict, valid: Callable[[], bool] | None = None) -> None:
            # never queue set-points while the bridge is down: roslibpy would replay them on reconnect
            if not bridge.connected:
                return
            if valid is None:
                t.publish(bridge._roslibpy.Message(msg))
                return
            payload = json.dumps({"op": "publish", "topic": topic, "msg": msg}).encode("utf8")
            bridge._send_if(payload, valid)

        return publish

    def _send_if(self, payload: bytes, valid: Callable[[], bool]) -> None:
        """Write `payload` from the reactor thread if `valid()` still holds there and the socket
        has nothing of ours waiting to go out (a hung bridge: the message would sit behind it)."""
        from twisted.internet import reactor  # noqa: PLC0415 - roslibpy's own transport

        def send() -> None:
            proto = getattr(self.ros.factory, "_proto", None)
            if proto is None or not valid():
                self.dropped += 1
                return
            transport = getattr(proto, "transport", None)
            backlog = len(getattr(transport, "dataBuffer", b"")) + int(
                getattr(transport, "_tempDataLen", 0)
            )
            if backlog:
                self.dropped += 1
                return
            proto.sendMessage(payload, isBinary=False)

        reactor.callFromThread(send)

    def on_close(self, callback: Callable[[], None]) -> None:
        self.ros.on("close", lambda *_: callback())

    def topics(self, timeout: float = 2.0) -> dict[str, str] | None:
        svc = self._roslibpy.Service(self.ros, "/rosapi/topics", "rosapi/Topics")
        try:
            res = svc.call(self._roslibpy.ServiceRequest({}), timeout=timeout)
        except Exception:
            return None
        names, types = list(res.get("topics", [])), list(res.get("types", []))
        return dict(zip(names, types + [""] * (len(names) - len(types))))

    def subscribers(self, topic: str, timeout: float = 2.0) -> list[str] | None:
        svc = self._roslibpy.Service(self.ros, "/rosapi/subscribers", "rosapi/Subscribers")
        try:
            res = svc.call(self._roslibpy.ServiceRequest({"topic": topic}), timeout=timeout)
        except Exception:
            return None
        return [str(n) for n in res.get("subscribers", [])]

    def _stop_trying(self) -> None:
        try:
            self.ros.factory.stopTrying()
        except Exception:
            pass

    def close(self) -> None:
        if self._closed:
            return
        self._closed = True
        for t in self._topics:
            try:
                if t.is_subscribed:
                    t.unsubscribe()
                if t.is_advertised:
                    t.unadvertise()
            except Exception:
                pass
        self._stop_trying()
        try:
            self.ros.close(timeout=2.0)
        except Exception:
            pass


# ---------------------------------------------------------------- the secondary task
class TaskSource(TypingProtocol):
    """The secondary task as the game reports it (game.link.GameLink is one). Optional extras
    the world calls when present: `reset()` when the robot is home for a new episode, and
    `check()` at every look, which raises a WorldError when the game has gone away."""

    def status(self) -> TaskStatus: ...


class ImmediateTask:
    """Stand-in for the secondary-task game: the episode clock runs as soon as the world is reset."""

    def reset(self) -> None:
        return None

    def status(self) -> TaskStatus:
        return TaskStatus(stage=RUNNING)


# ---------------------------------------------------------------- motions
@dataclass
class Motion:
    """A straight motion from one set-point to another that takes `duration_s` at the speed limits.

    It advances by "motion time": each set-point moves it on by at most the time since the last
    set-point went out (never more than one command period, so a late tick makes the motion
    slower, never faster: the streamer never catches up), and by no more than the Pacer allows
    over its window.
    """

    start: tuple[float, ...]
    goal: tuple[float, ...]
    duration_s: float
    elapsed_s: float = 0.0
    finished_at: float | None = None  # when the last set-point went out
    orientation_start: tuple[float, ...] | None = None
    orientation_goal: tuple[float, ...] | None = None

    @property
    def finished(self) -> bool:
        return self.elapsed_s >= self.duration_s

    def advance(self, dt: float) -> tuple[tuple[float, ...], tuple[float, ...] | None]:
        self.elapsed_s = min(self.duration_s, self.elapsed_s + max(0.0, dt))
        s = self.elapsed_s / self.duration_s if self.duration_s > 0 else 1.0
        if s >= 1.0:
            self.elapsed_s = self.duration_s
        p = tuple(a + s * (b - a) for a, b in zip(self.start, self.goal))
        q = None
        if self.orientation_start is not None and self.orientation_goal is not None:
            q = rosmsg.slerp(self.orientation_start, self.orientation_goal, s)
        return p, q


class Pacer:
    """How much motion time the next set-point may cover, so that the set-points never exceed
    the speed limits: not per tick, and not over any window of `window_s` (the sum of the motion
    time of the set-points sent within any window is at most the window)."""

    def __init__(self, period_s: float, window_s: float) -> None:
        self.period_s = period_s
        self.window_s = max(window_s, period_s)
        self.last_t: float | None = None
        self._sent: deque[tuple[float, float]] = deque()

    def allowance(self, now: float) -> float:
        dt = self.period_s if self.last_t is None else min(now - self.last_t, self.period_s)
        while self._sent and self._sent[0][0] <= now - self.window_s:
            self._sent.popleft()
        used = sum(u for _, u in self._sent)
        return max(0.0, min(dt, self.window_s - used))

    def spent(self, now: float, motion_s: float) -> None:
        self._sent.append((now, motion_s))
        self.last_t = now


def cartesian_motion(p0, q0, p1, q1, max_speed: float, max_turn: float) -> Motion:
    seconds = max(math.dist(p0, p1) / max_speed, rosmsg.quat_angle(q0, q1) / max_turn)
    return Motion(
        tuple(p0), tuple(p1), seconds, orientation_start=tuple(q0), orientation_goal=tuple(q1)
    )


def joint_motion(q0, q1, max_joint_speed: float) -> Motion:
    seconds = max(abs(b - a) for a, b in zip(q0, q1)) / max_joint_speed
    return Motion(tuple(q0), tuple(q1), seconds)


# ---------------------------------------------------------------- the world
@dataclass
class _Glove:
    t: float | None = None
    position: tuple[float, float, float] | None = None  # robot base frame
    normal: tuple[float, float, float] | None = None
    valid: bool = False
    grasp: bool | None = None  # None: the glove has no grasp signal


@dataclass
class EpisodeOutcome:
    """What one episode has seen of the object: created when the episode starts (the end of
    reset), so nothing observed before it (the move home after a handover, with the hand still
    open and the human still there) can mark it."""

    mark: str | None = None  # the experimenter's judgement
    released_at: float | None = None
    taken: bool = False
    was_at_object_open: bool = False


class RosWorld(World):
    """The real handover setup over rosbridge. See docs/ros.md for the laboratory side."""

    name = "ros"

    def __init__(
        self,
        protocol: Any,
        hardware: HardwareProfile,
        *,
        bridge: Bridge | None = None,
        task_source: TaskSource | None = None,
        rules: DetectRules | None = None,
        clock: Any = time.monotonic,
        natnet_receiver: Any = None,
        wait_first_s: float | None = None,
    ) -> None:
        self.protocol = protocol
        self.hw = hardware
        # a core Clock (its monotonic now()) or a plain callable; time.monotonic by default
        self.clock = clock.now if hasattr(clock, "now") else clock
        self.task_source = task_source if task_source is not None else ImmediateTask()
        ws = Workspace(
            tuple(hardware["calibration.workspace_lo"]), tuple(hardware["calibration.workspace_hi"])
        )
        self.rules = rules or DetectRules(
            workspace=ws, displacement_m=float(protocol.displacement_m)
        )
        self.partial_closure = float(protocol.partial_closure)
        # the protocol's motion_speed (<= 1) only ever slows the hardware profile's limits
        self.speed = min(1.0, float(getattr(protocol, "motion_speed", 1.0)))
        self.joint_mode = joint_command(hardware)
        self.state_is_joints = normalise_type(hardware["arm.state_type"]) in JOINT_STATE_TYPES
        self.rate_hz = float(hardware["arm.command_rate_hz"])
        self.pause_after_s = float(hardware["watchdog.pause_after_s"])
        self.setpoint_ttl_s = float(hardware["arm.setpoint_ttl_s"])
        self.pacer = Pacer(1.0 / self.rate_hz, float(hardware["limits.speed_window_s"]))
        self.seq = 0  # the set-points' sequence number (header.seq)
        self.epoch = 0  # a stop ends an epoch: set-points of an old one are never written
        self.paused_ticks = 0  # command ticks that sent nothing because a stream was stale
        self.sensor_period = 1.0 / float(hardware["watchdog.sensor_rate_hz"])
        self.wait_first_s = (
            float(hardware["bridge.connect_timeout_s"]) if wait_first_s is None else wait_first_s
        )
        self._R = np.array(hardware["calibration.rotation"], float)
        self._t = np.array(hardware["calibration.translation_m"], float)
        axis = np.array(hardware["calibration.palm_axis"], float)
        self._palm_axis = axis / np.linalg.norm(axis)

        self.lock = threading.RLock()
        self.watchdog = Watchdog(
            quiet_limit_s=float(hardware["watchdog.quiet_limit_s"]),
            tracking_invalid_trips=bool(hardware["watchdog.tracking_invalid_trips"]),
        )
        self.watchdog.add(TRACKING, max_jump=float(hardware["watchdog.max_hand_jump_m"]))
        self.watchdog.add(ROBOT, max_jump=float(hardware["watchdog.max_ee_jump_m"]))
        if hardware["hand.state_topic"]:
            self.watchdog.add(HAND)

        # the latest state, written by the bridge / receiver threads under self.lock
        self.glove = _Glove()
        self.ee_position: np.ndarray | None = None
        self.ee_orientation: tuple[float, ...] | None = None
        self.joints: tuple[float, ...] | None = None
        self.force_n = 0.0
        self.closure_measured: float | None = None
        self._glove_seq = 0
        self._glove_last_raw: tuple | None = None

        # what is commanded
        self.setpoint: tuple[float, ...] | None = None  # position (cartesian) or joints
        self.setpoint_q: tuple[float, ...] | None = None  # orientation (cartesian)
        self.motion: Motion | None = None
        self.closure_target = 1.0
        self.hand_done_at = 0.0
        self.halted = False
        #: (t, kind, msg) of the latest commands (set-points, hand, stops), for the record and the tests
        self.commands: deque[tuple[float, str, dict]] = deque(maxlen=5000)
        self.stop_log: list[Trip] = []

        # the episode's inferred object state (a new one at every episode start)
        self.episode = EpisodeOutcome()
        self._action: str | None = None
        self._loc = HOME  # home | moving | at_human, as the simulated worlds name it
        self._orient: str | None = None
        self._handover: tuple[float, float, float] | None = None

        self.bridge = (
            bridge
            if bridge is not None
            else RoslibpyBridge(
                hardware["bridge.host"],
                int(hardware["bridge.port"]),
                float(hardware["bridge.connect_timeout_s"]),
            )
        )
        self._closed = False
        self._awaiting: str | None = None  # a watchdog cause the experimenter has not acknowledged
        self._acknowledged = threading.Event()
        #: True: reset() waits (the arm still) until acknowledge(). False (colearn run): reset()
        #: raises WorldError("watchdog: ...") instead, so that the study loop pauses in plain
        #: sight and the runner calls acknowledge() when the experimenter resumes.
        self.wait_for_acknowledge = True
        # the guard exists before the first message can arrive (the callbacks use its lock)
        self.guard = Guard(
            self.watchdog, self._on_trip, period_s=self.sensor_period, clock=self.clock
        )
        self._wire(natnet_receiver)
        self._streamer = threading.Thread(
            target=self._stream, name="colearn-setpoints", daemon=True
        )
        self._streamer_halt = threading.Event()
        self._streamer.start()

    # ------------------------------------------------------------ wiring
    def _wire(self, natnet_receiver: Any) -> None:
        hw = self.hw
        b = self.bridge
        # one second of set-points: a publisher queue of 1 drops one whenever two meet (a double step)
        self._pub_arm = b.publisher(
            hw["arm.command_topic"], hw["arm.command_type"], queue_size=max(10, int(self.rate_hz))
        )
        self._pub_hand = b.publisher(hw["hand.command_topic"], hw["hand.command_type"])
        string_type = (
            "std_msgs/msg/String" if "/msg/" in hw["arm.state_type"] else "std_msgs/String"
        )  # ROS 2 spelling
        self._pub_action = (
            b.publisher(hw["bridge.action_topic"], string_type)
            if hw["bridge.action_topic"]
            else None
        )
        b.subscribe(hw["arm.state_topic"], hw["arm.state_type"], self._on_arm)
        if hw["arm.wrench_topic"]:
            b.subscribe(hw["arm.wrench_topic"], hw["arm.wrench_type"], self._on_wrench)
        if hw["hand.state_topic"]:
            b.subscribe(hw["hand.state_topic"], hw["hand.state_type"], self._on_hand)
        if hw["glove.grasp_topic"]:
            b.subscribe(hw["glove.grasp_topic"], hw["glove.grasp_type"], self._on_grasp)
        if hw["glove.source"] == "ros":
            b.subscribe(hw["glove.pose_topic"], hw["glove.pose_type"], self._on_glove_msg)
        else:
            self._natnet = natnet_receiver if natnet_receiver is not None else self._open_natnet()
        b.on_close(self._on_bridge_closed)

    def _open_natnet(self) -> Any:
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

    # ------------------------------------------------------------ sensor callbacks (bridge threads)
    def _trip_feed(self, trip: Trip | None) -> None:
        if trip is not None:
            self.guard.poke()

    def _on_arm(self, msg: dict) -> None:
        t = self.clock()
        try:
            if self.state_is_joints:
                r = rosmsg.read_joints(msg, self.hw["arm.state_type"], self.hw["arm.joint_names"])
                pos, rot = (
                    rosmsg.iiwa7_fk(r.positions, self.hw["arm.tool_offset_m"])
                    if all(math.isfinite(x) for x in r.positions)
                    else (np.full(3, math.nan), None)
                )
                stamp, joints, quat = (
                    r.stamp,
                    r.positions,
                    (rosmsg.matrix_to_quat(rot) if rot is not None else None),
                )
            else:
                p = rosmsg.read_pose(msg, self.hw["arm.state_type"])
                pos, stamp, joints, quat = np.array(p.position), p.stamp, None, p.orientation
        except rosmsg.MessageError as exc:
            with self.guard.lock:
                self._trip_feed(self.watchdog.lost(ROBOT, t, f"unreadable message ({exc})"))
            return
        with self.guard.lock:
            trip = self.watchdog.feed(ROBOT, t, joints or (), stamp=stamp, position=tuple(pos))
        if trip is None:
            with self.lock:
                self.ee_position, self.ee_orientation, self.joints = pos, quat, joints
        self._trip_feed(trip)

    def _on_wrench(self, msg: dict) -> None:
        try:
            force, _ = rosmsg.read_force(msg)
        except rosmsg.MessageError:
            return
        if math.isfinite(force):
            with self.lock:
                self.force_n = force
        else:
            with self.guard.lock:
                self._trip_feed(self.watchdog.lost(ROBOT, self.clock(), "NaN in the wrench"))

    def _on_hand(self, msg: dict) -> None:
        t = self.clock()
        try:
            closure, stamp = rosmsg.read_closure(msg, self.hw["hand.joint_name"])
        except rosmsg.MessageError as exc:
            with self.guard.lock:
                self._trip_feed(self.watchdog.lost(HAND, t, f"unreadable message ({exc})"))
            return
        with self.guard.lock:
            trip = self.watchdog.feed(HAND, t, (closure,), stamp=stamp)
        if trip is None:
            with self.lock:
                self.closure_measured = min(1.0, max(0.0, closure))
        self._trip_feed(trip)

    def _on_grasp(self, msg: dict) -> None:
        with self.lock:
            self.glove.grasp = rosmsg.read_bool(msg)

    def _on_glove_msg(self, msg: dict) -> None:
        t = self.clock()
        try:
            p = rosmsg.read_pose(msg, self.hw["glove.pose_type"])
        except rosmsg.MessageError as exc:
            with self.guard.lock:
                self._trip_feed(self.watchdog.lost(TRACKING, t, f"unreadable message ({exc})"))
            return
        stamp = p.stamp
        if stamp is None:
            # unstamped publishers: a pose repeated bit for bit is a frozen tracker, not a still hand
            raw = p.position + p.orientation
            if raw != self._glove_last_raw:
                self._glove_seq += 1
            self._glove_last_raw = raw
            stamp = float(self._glove_seq)
        self.on_glove(t, p.position, p.orientation, valid=True, stamp=stamp)

    def on_natnet_sample(self, sample: Any) -> None:
        """A NatNet frame (natnet.Sample): the glove's rigid body, or a frame without it."""
        body = sample.body
        t = self.clock()  # the world's clock, which may not be the receiver's monotonic one
        if body is None:
            self.on_glove(t, None, None, valid=False, stamp=float(sample.frame))
        else:
            self.on_glove(
                t, body.position, body.orientation, valid=body.valid, stamp=float(sample.frame)
            )

    def on_glove(
        self, t: float, position, orientation, *, valid: bool, stamp: float | None
    ) -> None:
        """One glove frame in the tracker's frame; transformed to the robot base frame here."""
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
        with self.guard.lock:
            trip = self.watchdog.feed(
                TRACKING,
                t,
                values,
                stamp=stamp,
                position=base_p,
                valid=valid and base_p is not None,
            )
        if trip is None:
            with self.lock:
                if valid and base_p is not None:
                    self.glove.position, self.glove.normal, self.glove.valid, self.glove.t = (
                        base_p,
                        normal,
                        True,
                        t,
                    )
                elif not valid:
                    self.glove.position, self.glove.normal, self.glove.valid, self.glove.t = (
                        None,
                        None,
                        False,
                        t,
                    )
        self._trip_feed(trip)

    def _on_bridge_closed(self) -> None:
        if self._closed:
            return
        with self.guard.lock:
            self._trip_feed(
                self.watchdog.lost("bridge", self.clock(), "rosbridge connection closed")
            )

    # ------------------------------------------------------------ commands
    def _publish_arm(
        self,
        setpoint: tuple[float, ...],
        orientation: tuple[float, ...] | None,
        kind: str,
        *,
        t: float | None = None,
        hold: bool = False,
    ) -> None:
        """One set-point (or a hold), numbered and stamped with the wall time: the driver side
        can drop one whose stamp is older than `arm.setpoint_ttl_s` (see docs/ros.md). A
        set-point is only written while its epoch lasts (a stop ends it) and within its TTL."""
        t = self.clock() if t is None else t
        self.seq += 1
        wall = time.time()
        if self.joint_mode:
            msg = rosmsg.joint_command(
                self.hw["arm.command_type"], setpoint, self.hw["arm.frame_id"], wall, seq=self.seq
            )
        else:
            msg = rosmsg.pose_command(
                self.hw["arm.command_type"],
                setpoint,
                orientation or (0, 0, 0, 1),
                self.hw["arm.frame_id"],
                wall,
                seq=self.seq,
            )
        if hold:
            self._pub_arm(msg)
        else:
            epoch, made, ttl = self.epoch, time.monotonic(), self.setpoint_ttl_s
            self._pub_arm(
                msg,
                valid=lambda: self.epoch == epoch and time.monotonic() - made <= ttl,
            )
        self.commands.append((t, kind, msg))

    def _publish_hand(self, closure: float, kind: str = "hand") -> None:
        with self.lock:
            now_closure = (
                self.closure_measured if self.closure_measured is not None else self.closure_target
            )
        seconds = max(
            0.05, abs(closure - now_closure) * float(self.hw["limits.closure_s"]) / self.speed
        )
        msg = rosmsg.hand_command(
            self.hw["hand.command_type"], self.hw["hand.joint_name"], closure, seconds
        )
        self._pub_hand(msg)
        t = self.clock()
        self.commands.append((t, kind, msg))
        with self.lock:
            self.closure_target = closure
            self.hand_done_at = t + seconds

    def _stale_streams(self, now: float) -> list[str]:
        """The required streams without a fresh message for longer than the pause limit: no
        set-point goes out while one is stale (the arm state may be old, the human unseen)."""
        with self.guard.lock:
            return [
                st.name
                for st in self.watchdog.streams.values()
                if st.required
                and (st.last_fresh is None or now - st.last_fresh > self.pause_after_s)
            ]

    def _stream(self) -> None:
        """Send the next set-point of the current motion every command period."""
        period = 1.0 / self.rate_hz
        next_t = self.clock()
        while not self._streamer_halt.is_set():
            self._stream_tick()
            next_t += period
            delay = next_t - self.clock()
            if delay < 0:
                next_t = self.clock()
                delay = 0
            self._streamer_halt.wait(delay)

    def _stream_tick(self) -> None:
        now = self.clock()
        # the guard's lock before (never inside) the world's: the guard takes them in that order
        stale = self._stale_streams(now)
        with self.lock:
            motion = self.motion
            if (
                motion is None
                or motion.finished
                or self.halted
                or self.watchdog.trip is not None
                or not self.bridge.connected
            ):
                return
            if stale:
                self.paused_ticks += 1
                return
            allowed = self.pacer.allowance(now)
            if allowed <= 0.0:
                return
            before = motion.elapsed_s
            p, q = motion.advance(allowed)
            self.pacer.spent(now, motion.elapsed_s - before)
            self.setpoint, self.setpoint_q = p, (q if q is not None else self.setpoint_q)
            self._publish_arm(p, self.setpoint_q, "setpoint", t=now)
            if motion.finished:
                motion.finished_at = now

    def _hold(self, kind: str) -> float:
        """Stop streaming and command the arm to stay at its last commanded set-point.

        Never at a measured pose: after a stream went quiet that pose is old, and a hold there
        moves the arm backwards. Set-points still queued towards the bridge are dropped (their
        epoch is over). Nothing is sent for an arm that was never commanded."""
        with self.lock:
            self.halted = True
            self.motion = None
            self.epoch += 1  # anything queued behind this stop is not sent
            if self.setpoint is not None:
                try:
                    self._publish_arm(self.setpoint, self.setpoint_q, kind, hold=True)
                except Exception:
                    pass  # a dead bridge: the controller holds the last set-point on its own
            closure = (
                self.closure_measured if self.closure_measured is not None else self.closure_target
            )
        try:
            self._publish_hand(closure, kind + "_hand")
        except Exception:
            pass
        return self.clock()

    def _on_trip(self, trip: Trip) -> float:
        t = self._hold("watchdog_stop")
        self.stop_log.append(trip.with_stop(t))
        self._acknowledged.clear()
        self._awaiting = trip.cause
        return t

    @property
    def robot_state(self) -> dict[str, str | None]:
        """Where the arm is in the task's words (home / moving / at_human), its hand-over
        orientation (drop / serve) and the action in progress, for the console."""
        with self.lock:
            return {"location": self._loc, "orientation": self._orient, "action": self._action}

    @property
    def awaiting_experimenter(self) -> str | None:
        """The watchdog's cause while the world waits for the experimenter, else None (also
        once acknowledged: the next reset may go on)."""
        cause = self._awaiting
        return None if cause is None or self._acknowledged.is_set() else cause

    def acknowledge(self) -> None:
        """The experimenter has seen the watchdog's stop and wants to go on: the next reset may
        move the arm again. Until then reset() waits: the robot never restarts by itself."""
        self._acknowledged.set()

    def stop(self) -> None:
        self._hold("stop")

    # ------------------------------------------------------------ the World interface
    def now(self) -> float:
        return self.clock()

    def _raise_if_tripped(self) -> None:
        with self.guard.lock:
            trip = self.guard.stopped or self.watchdog.trip
        if trip is not None:
            if self.guard.stopped is None:
                # tripped between the guard's looks: make sure the stop is out before raising
                deadline = self.clock() + 1.0
                while self.guard.stopped is None and self.clock() < deadline:
                    self.guard.poke()
                    time.sleep(0.001)
            cause = f"watchdog: {trip.cause}"
            stopped = self.guard.stopped
            delay = stopped.stop_delay_s if stopped is not None else None
            if delay is not None and delay > float(self.hw["watchdog.stop_within_s"]):
                # said, not hidden: the machine was too busy to stop within the profile's limit
                cause += f" (stop sent {delay * 1000:.0f} ms after detection, over the {self.hw['watchdog.stop_within_s'] * 1000:.0f} ms limit)"
            raise WorldError(cause)

    def _wait_for_streams(self) -> None:
        """Every required stream must have brought a fresh message since now before the arm moves
        (after a dropped bridge, old messages say nothing about the present)."""
        since = self.clock()
        deadline = since + self.wait_first_s
        while not self.bridge.connected:
            if self.clock() > deadline:
                raise WorldError(
                    f"rosbridge is not connected (waited {self.wait_first_s:g} s); is rosbridge running?"
                )
            time.sleep(0.02)
        while True:
            with self.guard.lock:
                silent = [
                    s.name
                    for s in self.watchdog.streams.values()
                    if s.required and (s.last_fresh is None or s.last_fresh < since)
                ]
            with self.lock:
                if self.ee_position is None and ROBOT not in silent:
                    silent.append(ROBOT)
            if not silent:
                return
            if self.clock() > deadline:
                topics = {
                    TRACKING: self.hw["glove.pose_topic"]
                    if self.hw["glove.source"] == "ros"
                    else "NatNet",
                    ROBOT: self.hw["arm.state_topic"],
                    HAND: self.hw["hand.state_topic"],
                }
                names = ", ".join(f"{n} ({topics.get(n, n)})" for n in silent)
                raise WorldError(f"no valid messages within {self.wait_first_s:g} s from: {names}")
            time.sleep(0.005)

    def reset(self) -> Signals:
        """Go home and close the hand. After a watchdog stop this first waits until the
        experimenter calls `acknowledge()`, then clears the trip (with `wait_for_acknowledge`
        False it raises the unacknowledged cause instead of waiting)."""
        if (
            self._awaiting is not None
            and not self.wait_for_acknowledge
            and not self._acknowledged.is_set()
        ):
            raise WorldError(
                f"watchdog: {self._awaiting} (the robot stays stopped until the experimenter resumes)"
            )
        while self._awaiting is not None and not self._acknowledged.wait(0.1):
            if self._closed:
                raise WorldError(
                    f"closed while waiting for the experimenter after: {self._awaiting}"
                )
        self._awaiting = None
        with self.guard.lock:
            self.guard.stopped = None
            self.watchdog.clear()
            self.watchdog.disarm()
        self._wait_for_streams()
        with self.guard.lock:
            self.watchdog.arm(self.clock())
        with self.lock:
            self.halted = False
            # what the move home sees is judged against a throw-away record, never the new episode's
            self.episode = EpisodeOutcome()
            self._action = None
        self._publish_hand(1.0)
        self._go_home()
        deadline = self.clock() + max(30.0, float(getattr(self.protocol, "reset_seconds", 8.0)) * 4)
        sig = self.advance(lambda s: s.motion_done, timeout=deadline - self.clock())
        if not sig.motion_done:
            self.stop()
            raise WorldError("the arm did not reach home in time")
        with self.lock:
            self.episode = EpisodeOutcome()  # the episode starts here, with nothing seen yet
        # the secondary task's button stage begins once the robot is home with the object
        reset_task = getattr(self.task_source, "reset", None)
        if callable(reset_task):
            reset_task()
        return self.signals()

    def _move_to(
        self, goal: tuple[float, ...], orientation: tuple[float, ...] | None = None
    ) -> None:
        """A speed-limited straight motion from the current set-point to `goal` (a tool position
        with `orientation`, or 7 joint angles in joint mode)."""
        hw = self.hw
        with self.lock:
            if self.joint_mode:
                start = self.setpoint or self.joints
                if start is None:
                    raise WorldError("no arm state yet: cannot plan a joint motion")
                self.motion = joint_motion(
                    start, goal, float(hw["limits.max_joint_speed_rad_s"]) * self.speed
                )
                return
            p0 = self.setpoint or (
                tuple(self.ee_position) if self.ee_position is not None else None
            )
            q0 = self.setpoint_q or self.ee_orientation or tuple(hw["poses.home_orientation"])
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

    def _go_home(self) -> None:
        hw = self.hw
        with self.lock:
            self._loc, self._orient, self._handover = HOME, None, None
        if self.joint_mode:
            self._move_to(tuple(hw["poses.home_joints"]))
        else:
            self._move_to(tuple(hw["poses.home_position"]), tuple(hw["poses.home_orientation"]))

    def _handover_target(self) -> tuple[float, float, float]:
        """Above the human hand if it is in the workspace (follow_hand), else the fixed handover
        point; clamped into the reach box, and kept once chosen (the PyBullet world's rule)."""
        hw = self.hw
        with self.lock:
            if self._handover is not None:
                return self._handover
            hand = self.glove.position if self.glove.valid else None
        target = tuple(hw["poses.handover_position"])
        if hw["poses.follow_hand"] and hand is not None and self.rules.workspace.contains(hand):
            target = (hand[0], hand[1], hand[2] + float(hw["poses.catch_above_m"]))
        lo, hi = hw["poses.reach_lo"], hw["poses.reach_hi"]
        clamped = tuple(min(max(v, a), b) for v, a, b in zip(target, lo, hi))
        with self.lock:
            self._handover = clamped  # type: ignore[assignment]
        return clamped  # type: ignore[return-value]

    def start(self, action: str) -> None:
        """The seven actions as the simulation moves: go_to_human sets off `en_route` of the way
        towards the handover point; drop / serve arrive there turned palm down / up (at home,
        for the flat learner, they only turn); the hand opens to partial_closure or fully."""
        self._raise_if_tripped()
        action = spaces.physical_action(action)
        if action not in spaces.ACTIONS:
            raise ValueError(f"unknown action {action!r}; allowed: {', '.join(spaces.ACTIONS)}")
        hw = self.hw
        with self.lock:
            self._action = action
            loc = self._loc
        if self._pub_action is not None:
            self._pub_action({"data": action})
        if action == spaces.WAIT:
            return
        if action == spaces.GO_TO_HUMAN:
            if loc != HOME:
                return  # already on the way or there: nothing to do
            f = float(hw["poses.en_route"])
            if self.joint_mode:
                home, there = (
                    np.array(hw["poses.home_joints"]),
                    np.array(hw["poses.handover_joints"]),
                )
            else:
                home, there = np.array(hw["poses.home_position"]), np.array(self._handover_target())
            via = tuple(float(x) for x in home + f * (there - home))
            self._move_to(via, None)
            with self.lock:
                self._loc = MOVING
        elif action in (spaces.DROP, spaces.SERVE):
            if self.joint_mode:
                goal = tuple(hw[f"poses.{action}_joints"])
                self._move_to(goal)
                with self.lock:
                    self._loc, self._orient = (AT_HUMAN if loc != HOME else HOME), action
                return
            orientation = tuple(hw[f"poses.{action}_orientation"])
            if loc == HOME:
                self._move_to(tuple(hw["poses.home_position"]), orientation)
            else:
                if loc == MOVING:
                    with self.lock:
                        self._handover = None  # the hand may have come in since the robot set off
                self._move_to(self._handover_target(), orientation)
                with self.lock:
                    self._loc = AT_HUMAN
            with self.lock:
                self._orient = action
        elif action == spaces.OPEN_PARTIAL:
            with self.lock:
                already = self.closure_target <= self.partial_closure
            if not already:
                self._publish_hand(self.partial_closure)
        elif action == spaces.OPEN_FULL:
            self._publish_hand(0.0)

    def advance(self, until: Until, timeout: float) -> Signals:
        deadline = self.clock() + max(0.0, timeout)
        check_task = getattr(
            self.task_source, "check", None
        )  # the game link raises if the game went away
        while True:
            self._raise_if_tripped()
            if callable(check_task):
                check_task()
            sig = self.signals()
            if until(sig) or self.clock() >= deadline:
                return sig
            time.sleep(min(self.sensor_period, max(0.0, deadline - self.clock())))

    def operator_mark(self, outcome: str) -> None:
        """The experimenter's judgement of the object: `success` (the human holds it) or `drop`."""
        if outcome not in MARKS:
            raise ValueError(f"unknown mark {outcome!r}; allowed: {', '.join(MARKS)}")
        with self.lock:
            self.episode.mark = outcome

    def _tcp(self) -> np.ndarray | None:
        return self.ee_position

    def _contacts(
        self,
        t: float,
        closure: float,
        hand_at_object: bool,
        grasping: bool,
        grasp_signal: bool | None = None,
    ) -> frozenset[str]:
        """Object contacts inferred from closure and glove (the real robot cannot sense them).

        - the robot hand holds the object while its closure is above the holding threshold and
          the object has not been taken or released;
        - the human hand touches it when the glove is at the robot hand (and, with a grasp
          signal, grasps);
        - released (closure at or below the threshold) with the human at the object: the human
          holds it; released with nobody there: on the floor after `outcome.fall_s`;
        - a partly open hand that the grasping glove leaves by more than `take_away_m` after
          being at the object: the human took it out (strategy S3).
        The experimenter's mark overrides all of it; in `operator` mode only the mark decides.
        """
        ep = self.episode
        if ep.mark == SUCCESS:
            return frozenset({HUMAN_HAND})
        if ep.mark == DROP:
            return frozenset({FLOOR})
        inferred = self.hw["outcome.mode"] == "inferred"
        holds = closure > self.rules.holds_above
        contacts: set[str] = set()
        if not holds and ep.released_at is None:
            ep.released_at = t
            if hand_at_object and grasping:
                ep.taken = True
        if ep.taken and inferred:
            return frozenset({HUMAN_HAND})
        if holds:
            contacts.add(ROBOT_HAND)
            if hand_at_object and grasping:
                contacts.add(HUMAN_HAND)
            partly_open = closure <= self.rules.closed_above
            if partly_open and hand_at_object and grasping:
                ep.was_at_object_open = True
            elif partly_open and ep.was_at_object_open and grasp_signal is not False and inferred:
                # without a grasp signal a hand that leaves the open hand after being at the
                # object is taken to carry it (the experimenter's mark corrects a wrong guess)
                with self.lock:
                    pos, tcp = self.glove.position, self._tcp()
                if (
                    pos is not None
                    and tcp is not None
                    and math.dist(pos, tcp) > float(self.hw["calibration.take_away_m"])
                ):
                    ep.taken = True
                    return frozenset({HUMAN_HAND})
            return frozenset(contacts)
        if not inferred:
            return frozenset()
        if hand_at_object and grasping:
            ep.taken = True
            return frozenset({HUMAN_HAND})
        if ep.released_at is not None and t - ep.released_at >= float(self.hw["outcome.fall_s"]):
            return frozenset({FLOOR})
        return frozenset()  # falling

    def signals(self) -> Signals:
        t = self.clock()
        with self.lock:
            glove = _Glove(
                self.glove.t,
                self.glove.position,
                self.glove.normal,
                self.glove.valid,
                self.glove.grasp,
            )
            closure = (
                self.closure_measured if self.closure_measured is not None else self.closure_target
            )
            ee = self.ee_position
            if self.joint_mode:
                cmd = (
                    rosmsg.iiwa7_fk(self.setpoint, self.hw["arm.tool_offset_m"])[0]
                    if self.setpoint is not None
                    else None
                )
            else:
                cmd = np.array(self.setpoint) if self.setpoint is not None else None
            displacement = (
                float(np.linalg.norm(ee - cmd)) if ee is not None and cmd is not None else 0.0
            )
            turned = (
                self.joint_mode
                or self.ee_orientation is None
                or self.setpoint_q is None
                or rosmsg.quat_angle(self.ee_orientation, self.setpoint_q) <= ARRIVED_RAD
            )
            arrived = self.motion is None or (
                self.motion.finished
                and (
                    # the arm has arrived, or has had time to (a pulled arm never quite does)
                    (displacement <= ARRIVED_M and turned)
                    or (
                        self.motion.finished_at is not None
                        and t - self.motion.finished_at >= SETTLE_S
                    )
                )
            )
            motion_done = arrived and t >= self.hand_done_at
            if self.hw["hand.state_topic"] and self.closure_measured is not None:
                motion_done = (
                    motion_done and abs(self.closure_measured - self.closure_target) <= 0.05
                )
            force = self.force_n
        hand_at_object = (
            glove.valid
            and glove.position is not None
            and ee is not None
            and math.dist(glove.position, ee) <= float(self.hw["calibration.grasp_radius_m"])
        )
        grasping = hand_at_object if glove.grasp is None else (glove.grasp and hand_at_object)
        with self.lock:
            contacts = self._contacts(t, closure, hand_at_object, grasping, glove.grasp)
        return Signals(
            t=t,
            hand_position=glove.position if glove.valid else None,
            palm_normal=glove.normal if glove.valid else None,
            ee_displacement_m=displacement,
            closure=closure,
            object_contacts=contacts,
            human_grasping=bool(grasping),
            motion_done=bool(motion_done),
            task=self.task_source.status(),
            ee_force_n=force,
        )

    def end_episode(self, score: float) -> None:
        return None

    def close(self) -> None:
        if self._closed:
            return
        with self.lock:
            moving = self.motion is not None and not self.motion.finished
        if moving and self.bridge.connected:
            self._hold("close")  # leave the arm holding where it is, not half-way through a motion
        self._closed = True
        self._streamer_halt.set()
        self._streamer.join(timeout=1.0)
        self.guard.close()
        natnet = getattr(self, "_natnet", None)
        if natnet is not None:
            natnet.close()
        self.bridge.close()


def protocol_overrides(hardware: HardwareProfile) -> dict[str, list[float]]:
    """The protocol keys a hardware profile decides: the calibrated workspace box.

    detect() judges `hand_in_ws` with the protocol's workspace; a study on the real robot
    should use the box recorded by `colearn calibrate`: protocol.with_overrides(these).
    """
    return {
        "workspace_lo": list(hardware["calibration.workspace_lo"]),
        "workspace_hi": list(hardware["calibration.workspace_hi"]),
    }


def make_ros_world(
    protocol: Any, hardware: str | HardwareProfile, task_source: TaskSource | None = None, **kw: Any
) -> RosWorld:
    """The factory the wiring calls for `--world ros --hardware NAME_OR_PATH`."""
    profile = hardware if isinstance(hardware, HardwareProfile) else load_hardware(hardware)
    return RosWorld(protocol, profile, task_source=task_source, **kw)
