"""A rosbridge v2 protocol server on 127.0.0.1 for the tests, and a kinematic laboratory behind it.

`RosbridgeServer` speaks the rosbridge JSON operations roslibpy uses (advertise, unadvertise,
subscribe, unsubscribe, publish, call_service) over a websocket, on an ephemeral port, in its
own thread. It records every message clients publish with its arrival time, forwards them to
subscribed clients and to server-side handlers, and answers /rosapi/topics and
/rosapi/subscribers. Between clients it routes as rosbridge does (one ROS node for them all): a
client's advertise or subscribe gives the topic its type in the graph, another type is refused
with rosbridge's status message, and every subscribed client (the publisher too) gets a message.
So the laboratory can also be a client of it (ros_lab_client.py), as it must be of a real bridge.

`KinematicLab` is the robot, the hand and the glove behind it, driven by a hardware profile: the
end effector follows the last set-point (plus a pull offset the test sets), the hand closure
moves towards its trajectory's target at the commanded speed, the glove reports a scripted pose.
Faults are switches: a silent or frozen tracker, NaN, a jump, a silent arm, a dropped bridge.
"""

from __future__ import annotations

import asyncio
import json
import math
import threading
import time
from collections import defaultdict, deque
from collections.abc import Callable
from typing import Any

import numpy as np
import websockets

from colearn_cli.worlds import rosmsg
from colearn_cli.worlds.hardware import (
    JOINT_STATE_TYPES,
    HardwareProfile,
    joint_command,
    normalise_type,
)

#: the node rosbridge_websocket.launch starts: every client's publishers and subscribers are its
ROSBRIDGE_NODE = "/rosbridge_websocket"


class RosbridgeServer:
    def __init__(self, host: str = "127.0.0.1") -> None:
        self.host = host
        self.port = 0
        self.received: list[
            tuple[float, str, dict]
        ] = []  # (monotonic, topic, msg) published by clients
        self.advertised: dict[str, str] = {}
        self.handlers: dict[str, list[Callable[[dict], None]]] = defaultdict(list)
        self.services: dict[str, Callable[[dict], dict]] = {
            "/rosapi/topics": self._rosapi_topics,
            "/rosapi/subscribers": self._rosapi_subscribers,
        }
        self.drivers: dict[str, str] = {}  # topic -> the node that subscribes it server-side
        #: topic -> the type the ROS graph has for it (its driver's): a client's advertise,
        #: publish or subscribe of another type is refused as rosbridge refuses it
        self.established: dict[str, str] = {}
        self.log: list[str] = []  # what rosbridge would log (its refusals)
        self.queue_sizes: dict[str, int] = {}
        self._levels: dict[Any, str] = {}
        #: rosbridge_suite (ROS 1 and ROS 2) has no set_level operation and sends no status
        #: message: its Protocol.log writes a refusal to the node's log only. True makes this
        #: server answer set_level and send v2 status messages, as the protocol's spec
        #: describes them, for a bridge that implements that part
        self.status_replies = False
        #: None: server-side subscribers get each message at once; a number: they are served
        #: that often, from a queue of the advertised queue_size (rosbridge's publisher queue)
        self.deliver_every_s: float | None = None
        self.queue_drops = 0
        self._queues: dict[str, deque] = {}
        self._refused: set[tuple[Any, str]] = set()
        self.refuse = False
        self.hung = False  # stopped (SIGSTOP): reads nothing, forwards nothing, sockets stay open
        self._running: asyncio.Event | None = None
        self._subs: dict[str, set] = defaultdict(set)
        self._clients: set = set()
        #: each client's outgoing messages, written in order by its own writer task
        self._outbox: dict[Any, asyncio.Queue] = {}
        self._loop = asyncio.new_event_loop()
        self._ready = threading.Event()
        self._server: Any = None
        self._deliverer: Any = None
        self._thread = threading.Thread(target=self._run, name="test-rosbridge", daemon=True)
        self._thread.start()
        if not self._ready.wait(10):
            raise RuntimeError("the test rosbridge server did not start")

    # ---------------------------------------------------------- the loop
    def _run(self) -> None:
        asyncio.set_event_loop(self._loop)
        self._loop.run_until_complete(self._start())
        self._ready.set()
        self._loop.run_forever()

    async def _start(self) -> None:
        self._running = asyncio.Event()
        self._running.set()
        self._deliverer = asyncio.ensure_future(self._deliver())
        self._server = await websockets.serve(self._handle, self.host, 0)
        self.port = self._server.sockets[0].getsockname()[1]

    async def _handle(self, ws: Any) -> None:
        if self.refuse:
            await ws.close()
            return
        self._clients.add(ws)
        outbox: asyncio.Queue = asyncio.Queue()
        self._outbox[ws] = outbox
        writer = asyncio.ensure_future(self._write(ws, outbox))
        try:
            async for raw in ws:
                await self._running.wait()  # a hung bridge leaves what comes in unread
                await self._on_message(ws, json.loads(raw))
        except websockets.ConnectionClosed:
            pass
        finally:
            self._clients.discard(ws)
            for subs in self._subs.values():
                subs.discard(ws)
            self._outbox.pop(ws, None)
            writer.cancel()

    async def _write(self, ws: Any, outbox: asyncio.Queue) -> None:
        """One client's writer: its messages in the order they were sent, at its own pace.

        rosbridge gives every client its own handler: a message is queued on that client's
        connection (tornado's write_message, unbounded, in order), so a client that reads
        slowly falls behind alone. This server awaited each subscriber's send in turn: a send
        to a client that had begun to close waits for websockets' close timeout (10 s), so one
        closing or stalled client held back every other client's messages, which then came
        in a burst of old ones (and a client's own publish, echoed back to it while it
        closed, held up its own close)."""
        while True:
            data = await outbox.get()
            assert self._running is not None
            await self._running.wait()  # a hung bridge writes nothing, what is queued waits
            try:
                await ws.send(data)
            except websockets.ConnectionClosed:
                return

    def _out(self, ws: Any, data: str) -> None:
        outbox = self._outbox.get(ws)
        if outbox is not None:
            outbox.put_nowait(data)

    async def _deliver(self) -> None:
        while True:
            await asyncio.sleep(self.deliver_every_s or 0.05)
            if self.deliver_every_s is None:
                continue
            for topic, q in list(self._queues.items()):
                while q:
                    msg = q.popleft()
                    for h in list(self.handlers.get(topic, ())):
                        h(msg)

    async def _refuse(self, ws: Any, op: str, m: dict, established: str) -> None:
        """rosbridge's answer to a type conflict: its TypeConflictException's text, logged as
        "[Client N] [id: ID] op: text", and nothing sent to the client (rosbridge_library's
        Protocol.log goes to rospy's log only). With status_replies, a client that asked for it
        with set_level also gets a v2 status message {"op": "status", "level": "error",
        "msg": ..., "id": ...}."""
        text = (
            f"{op}: Tried to register topic {m.get('topic')} with type {m.get('type')} "
            f"but it is already established with type {established}"
        )
        self.log.append(text)
        if self.status_replies and self._levels.get(ws, "none") in ("error", "warning", "info"):
            status = {"op": "status", "level": "error", "msg": text}
            if m.get("id") is not None:
                status["id"] = m["id"]
            self._out(ws, json.dumps(status))

    def _conflict(self, topic: str, msg_type: str) -> str:
        established = self.established.get(topic, "")
        if established and msg_type and normalise_type(established) != normalise_type(msg_type):
            return established
        return ""

    async def _on_message(self, ws: Any, m: dict) -> None:
        op = m.get("op")
        topic = m.get("topic", "")
        if op == "set_level":
            if not self.status_replies:
                # rosbridge_suite: "Unknown operation: set_level. Allowed operations: ..."
                self.log.append(f"Unknown operation: {op}")
                return
            self._levels[ws] = str(m.get("level", "none"))
        elif op == "advertise":
            established = self._conflict(topic, m.get("type", ""))
            if established:
                self._refused.add((ws, topic))
                await self._refuse(ws, "advertise", m, established)
                return
            self.advertised[topic] = m.get("type", "")
            # rosbridge makes a rospy publisher: the master has the topic with its type now,
            # and another client's advertise or subscribe of another type is refused
            if m.get("type"):
                self.established.setdefault(topic, m["type"])
            self.queue_sizes[topic] = int(m.get("queue_size", 100))
        elif op == "unadvertise":
            self.advertised.pop(topic, None)
        elif op == "subscribe":
            established = self._conflict(topic, m.get("type", ""))
            if established:
                await self._refuse(ws, "subscribe", m, established)
                return
            self._subs[topic].add(ws)
            self.advertised.setdefault(topic, m.get("type", ""))
            if m.get("type"):  # a rospy subscriber sets the type the master did not have yet
                self.established.setdefault(topic, m["type"])
        elif op == "unsubscribe":
            self._subs[topic].discard(ws)
        elif op == "publish":
            if (ws, topic) in self._refused:
                await self._refuse(ws, "publish", m, self.established[topic])
                return
            msg = m.get("msg", {})
            self.received.append((time.monotonic(), topic, msg))
            if self.deliver_every_s is not None and topic in self.handlers:
                # a ROS publisher with the advertised queue size, its subscriber served only
                # every deliver_every_s: what does not fit in the queue is dropped, oldest first
                q = self._queues.setdefault(topic, deque(maxlen=self.queue_sizes.get(topic, 100)))
                if len(q) == q.maxlen:
                    self.queue_drops += 1
                q.append(msg)
            else:
                for h in list(self.handlers.get(topic, ())):
                    h(msg)
            # rospy delivers to every subscriber of the topic, the bridge's own included: a
            # client subscribed to what it publishes gets its own messages back, as from rosbridge
            await self._send(topic, msg)
        elif op == "call_service":
            handler = self.services.get(m.get("service", ""))
            reply = {"op": "service_response", "id": m.get("id"), "service": m.get("service")}
            if handler is None:
                reply.update(values=f"no service {m.get('service')}", result=False)
            else:
                reply.update(values=handler(m.get("args", {})), result=True)
            self._out(ws, json.dumps(reply))

    async def _send(self, topic: str, msg: dict) -> None:
        if self.hung:
            return  # what ROS publishes meanwhile never reaches the clients
        data = json.dumps({"op": "publish", "topic": topic, "msg": msg})
        for ws in self._subs.get(topic, ()):
            self._out(ws, data)

    def _rosapi_subscribers(self, args: dict) -> dict:
        topic = args.get("topic", "")
        nodes = [self.drivers[topic]] if topic in self.drivers else []
        if self._subs.get(topic):
            # every client's subscription is rosbridge's own node's, as rosapi lists it
            nodes.append(ROSBRIDGE_NODE)
        return {"subscribers": nodes}

    def _rosapi_topics(self, _args: dict) -> dict:
        # the graph's type (its driver's) wins over a client's, as rosapi asks the ROS master
        names = sorted(set(self.advertised) | set(self.established))
        types = [self.established.get(n) or self.advertised.get(n, "") for n in names]
        return {"topics": names, "types": types}

    # ---------------------------------------------------------- from other threads
    def publish(self, topic: str, msg: dict, msg_type: str = "") -> None:
        """Publish as a ROS node would (thread-safe)."""
        if msg_type:
            self.advertised.setdefault(topic, msg_type)
            self.established.setdefault(topic, msg_type)
        asyncio.run_coroutine_threadsafe(self._send(topic, msg), self._loop)

    def on(
        self,
        topic: str,
        handler: Callable[[dict], None],
        msg_type: str = "",
        node: str = "/test_driver",
    ) -> None:
        """A server-side subscriber (the robot driver): rosapi lists its topic and the node."""
        self.handlers[topic].append(handler)
        self.advertised.setdefault(topic, msg_type)
        if msg_type:
            self.established.setdefault(topic, msg_type)
        self.drivers[topic] = node

    def hang(self) -> None:
        """Stop the bridge as SIGSTOP does: it reads and forwards nothing, the sockets stay open
        (what clients send meanwhile waits in the socket and is read on `resume`)."""
        self.hung = True
        self._loop.call_soon_threadsafe(self._running.clear)

    def resume(self) -> None:
        self.hung = False
        self._loop.call_soon_threadsafe(self._running.set)

    def subscribers(self, topic: str) -> int:
        return len(self._subs.get(topic, ()))

    def drop_clients(self, refuse: bool = True) -> None:
        """Cut every client connection (the bridge machine went away); optionally refuse new ones."""
        self.refuse = refuse

        async def _drop() -> None:
            for ws in list(self._clients):
                ws.transport.abort() if getattr(ws, "transport", None) else await ws.close()

        asyncio.run_coroutine_threadsafe(_drop(), self._loop).result(5)

    def messages(self, topic: str) -> list[tuple[float, dict]]:
        return [(t, m) for t, tp, m in list(self.received) if tp == topic]

    def close(self) -> None:
        async def _close() -> None:
            self._server.close()
            for ws in list(self._clients):
                await ws.close()
            # the queue deliverer runs forever: cancelled and awaited here, or asyncio reports
            # "Task was destroyed but it is pending!" when the loop is collected
            self._deliverer.cancel()
            try:
                await self._deliverer
            except asyncio.CancelledError:
                pass

        try:
            asyncio.run_coroutine_threadsafe(_close(), self._loop).result(5)
        except Exception:
            pass
        self._loop.call_soon_threadsafe(self._loop.stop)
        self._thread.join(timeout=5)


class KinematicLab:
    """The robot, the hand and the glove behind the test bridge, at `rate_hz`.

    The glove is given in the tracker frame (the profile's calibration maps it to the base
    frame). `glove_mode`: "ok", "silent" (no messages), "frozen" (the same stamp again and
    again), "nan" (a NaN coordinate), "jump" (every other frame 1 m away).
    """

    def __init__(self, server: Any, hw: HardwareProfile, rate_hz: float = 100.0) -> None:
        #: how the lab's nodes talk ROS: the test server's own handlers, or a client of a bridge
        #: (ros_lab_client.BridgeClientLink); either has publish(topic, msg, type) and on(...)
        self.server = server
        #: the driver-side check of docs/ros.md: drop a set-point whose stamp is older than this
        self.ttl_s: float | None = None
        self.accepted: list[tuple[float, tuple[float, ...]]] = []  # (monotonic, position or joints)
        self.ignore_commands = False
        self.expired = 0
        self.hw = hw
        self.rate_hz = rate_hz
        self.joint_mode = joint_command(hw)
        self.state_is_joints = normalise_type(hw["arm.state_type"]) in JOINT_STATE_TYPES
        self.lock = threading.Lock()
        self._home()
        self.last_command_t = 0.0
        self.pull = np.zeros(3)  # the human's pull displaces the compliant arm from its set-point
        self.pull_goal = np.zeros(3)
        self.pull_speed = 0.5  # m/s
        self.force_n = 0.0
        self.closure = 1.0
        self.closure_target = 1.0
        self.closure_rate = 1.0 / float(hw["limits.closure_s"])
        self.glove_position = (0.0, 0.0, 0.0)  # tracker frame
        self.glove_goal = self.glove_position
        self.glove_speed = 2.0  # m/s, a brisk hand
        self.glove_orientation = (0.0, 0.0, 0.0, 1.0)
        self.glove_mode = "ok"
        self.arm_silent = False
        self.hand_silent = False
        self.arm_nan = False
        self._seq = 0
        self._stop = threading.Event()
        server.on(hw["arm.command_topic"], self._on_arm_command, hw["arm.command_type"])
        server.on(hw["hand.command_topic"], self._on_hand_command, hw["hand.command_type"])
        self._thread = threading.Thread(target=self._run, name="test-kinematic-lab", daemon=True)
        self._thread.start()

    def _home(self) -> None:
        hw = self.hw
        self.ee = np.array(hw["poses.home_position"], float)
        self.ee_q = tuple(hw["poses.home_orientation"])
        self.q = tuple(hw["poses.home_joints"]) if self.joint_mode else (0.0,) * 7
        if self.joint_mode:
            pos, rot = rosmsg.iiwa7_fk(self.q, hw["arm.tool_offset_m"])
            self.ee, self.ee_q = pos, rosmsg.matrix_to_quat(rot)

    # ---------------------------------------------------------- commands in
    def _on_arm_command(self, msg: dict) -> None:
        if self.ignore_commands:
            return  # a driver in the wrong mode, or one that never got the message
        if self.ttl_s is not None:
            stamp = rosmsg.header_stamp(
                msg.get("header") or msg.get("poseStamped", {}).get("header")
            )
            if stamp is not None and time.time() - stamp > self.ttl_s:
                self.expired += 1
                return
        with self.lock:
            self.last_command_t = time.monotonic()
            if self.joint_mode:
                t = normalise_type(self.hw["arm.command_type"])
                if t == "lbr_fri_idl/LBRJointPositionCommand":
                    self.q = tuple(float(x) for x in msg["joint_position"])
                else:
                    self.q = tuple(float(msg["position"][f"a{i}"]) for i in range(1, 8))
                pos, rot = rosmsg.iiwa7_fk(self.q, self.hw["arm.tool_offset_m"])
                self.ee, self.ee_q = pos, rosmsg.matrix_to_quat(rot)
            else:
                r = rosmsg.read_pose(msg, self.hw["arm.command_type"])
                self.ee, self.ee_q = np.array(r.position), r.orientation
            self.accepted.append((self.last_command_t, tuple(float(x) for x in self.ee)))

    def _on_hand_command(self, msg: dict) -> None:
        point = msg["points"][-1]
        d = point["time_from_start"]
        seconds = (
            float(d.get("secs", d.get("sec", 0)))
            + float(d.get("nsecs", d.get("nanosec", 0))) * 1e-9
        )
        with self.lock:
            target = float(point["positions"][0])
            self.closure_rate = max(abs(target - self.closure) / max(seconds, 1e-3), 1e-3)
            self.closure_target = target

    def restore(self) -> None:
        """Every fault switched off, the driver obeying, the arm at home, the hand closed, the
        person's hand back at rest (for a lab that serves one test after another)."""
        with self.lock:
            self._home()
            self.closure = self.closure_target = 1.0
            self.glove_mode = "ok"
            self.arm_silent = self.hand_silent = self.arm_nan = False
            self.ignore_commands = False
            self.ttl_s = None
            self.pull = np.zeros(3)
            self.pull_goal = np.zeros(3)
            self.force_n = 0.0
        self.set_glove_base((0.2, 0.6, 0.3), palm_up=False, jump=True, wait=False)

    # ---------------------------------------------------------- what the test sees
    def set_glove_base(
        self,
        position: tuple[float, float, float],
        palm_up: bool = True,
        *,
        jump: bool = False,
        wait: bool = True,
    ) -> None:
        """Send the glove to a base-frame position (inverting the calibration), palm up or down.

        It moves there at `glove_speed` like a hand would (`jump`: at once, as a tracker glitch)."""
        R = np.array(self.hw["calibration.rotation"], float)
        t = np.array(self.hw["calibration.translation_m"], float)
        p = R.T @ (np.array(position, float) - t)
        axis = np.array(self.hw["calibration.palm_axis"], float)
        axis = axis / np.linalg.norm(axis)
        want = R.T @ np.array([0.0, 0.0, 1.0 if palm_up else -1.0])
        # the rotation taking the palm axis onto `want` (body -> tracker)
        v = np.cross(axis, want)
        c = float(axis @ want)
        if np.linalg.norm(v) < 1e-9:
            rot = (
                np.eye(3)
                if c > 0
                else rosmsg.quat_to_matrix((1.0, 0.0, 0.0, 0.0))
                if abs(axis[0]) < 0.9
                else rosmsg.quat_to_matrix((0.0, 1.0, 0.0, 0.0))
            )
        else:
            vx = np.array([[0, -v[2], v[1]], [v[2], 0, -v[0]], [-v[1], v[0], 0]])
            rot = np.eye(3) + vx + vx @ vx * (1 / (1 + c))
        with self.lock:
            if jump:
                self.glove_position = tuple(float(x) for x in p)
            self.glove_goal = tuple(float(x) for x in p)
            self.glove_orientation = rosmsg.matrix_to_quat(rot)
        if wait:
            self.wait_glove()

    def wait_glove(self, timeout: float = 5.0) -> None:
        """Until the glove has arrived where it was sent (it moves at `glove_speed`)."""
        deadline = time.monotonic() + timeout
        while time.monotonic() < deadline:
            with self.lock:
                if self.glove_position == self.glove_goal:
                    break
            time.sleep(0.005)
        time.sleep(3.0 / self.rate_hz)  # and the world has heard it

    def glove_at_robot_hand(
        self, offset: float = 0.0, palm_up: bool = True, wait: bool = True
    ) -> None:
        with self.lock:
            ee = self.ee + self.pull
        self.set_glove_base(
            (float(ee[0]) + offset, float(ee[1]), float(ee[2])), palm_up=palm_up, wait=wait
        )

    def actual_ee(self) -> np.ndarray:
        with self.lock:
            return self.ee + self.pull

    # ---------------------------------------------------------- the loop
    def _run(self) -> None:
        # the lab moves by the time that really passed, so a loaded machine slows nothing down
        period = 1.0 / self.rate_hz
        last = time.monotonic()
        while not self._stop.wait(period):
            now = time.monotonic()
            self.tick(min(now - last, 0.05))
            last = now

    def tick(self, dt: float) -> None:
        hw = self.hw
        with self.lock:
            self._seq += 1
            now = time.time()
            step = self.closure_rate * dt
            if abs(self.closure_target - self.closure) <= step:
                self.closure = self.closure_target
            else:
                self.closure += math.copysign(step, self.closure_target - self.closure)
            gp, goal = np.array(self.glove_position), np.array(self.glove_goal)
            gap = float(np.linalg.norm(goal - gp))
            reach = self.glove_speed * dt
            self.glove_position = (
                self.glove_goal
                if gap <= reach
                else tuple(float(x) for x in gp + (goal - gp) * (reach / gap))
            )
            gap = self.pull_goal - self.pull
            reach = self.pull_speed * dt
            dist = float(np.linalg.norm(gap))
            self.pull = self.pull_goal.copy() if dist <= reach else self.pull + gap * (reach / dist)
            ee = self.ee + self.pull
            ee_q, q, closure, seq = self.ee_q, self.q, self.closure, self._seq
            glove_p, glove_q, mode = self.glove_position, self.glove_orientation, self.glove_mode
            arm_silent, hand_silent, arm_nan = self.arm_silent, self.hand_silent, self.arm_nan
        ros2 = "/msg/" in hw["arm.state_type"]
        if not arm_silent:
            st = normalise_type(hw["arm.state_type"])
            if arm_nan:
                ee = np.array([math.nan, 0.0, 0.0])
                q = (math.nan,) * 7
            if st == "lbr_fri_idl/LBRState":
                sec = int(now)
                msg = {
                    "measured_joint_position": list(q),
                    "commanded_joint_position": list(q),
                    "time_stamp_sec": sec,
                    "time_stamp_nano_sec": int((now - sec) * 1e9),
                }
            elif st == "sensor_msgs/JointState":
                msg = {
                    "header": rosmsg.header("", now, ros2),
                    "name": list(hw["arm.joint_names"]),
                    "position": list(q),
                }
            elif st == "iiwa_msgs/JointPosition":
                msg = rosmsg.joint_command("iiwa_msgs/JointPosition", q, "", now)
            else:
                msg = rosmsg.pose_command(hw["arm.state_type"], ee, ee_q, hw["arm.frame_id"], now)
            self.server.publish(hw["arm.state_topic"], msg, hw["arm.state_type"])
            if hw["arm.wrench_topic"]:
                wrench = {
                    "header": rosmsg.header("", now, ros2),
                    "wrench": {
                        "force": {"x": self.force_n, "y": 0.0, "z": 0.0},
                        "torque": {"x": 0.0, "y": 0.0, "z": 0.0},
                    },
                }
                if normalise_type(hw["arm.wrench_type"]) == "iiwa_msgs/CartesianWrench":
                    wrench = {"wrench": wrench}  # iiwa_msgs/CartesianWrench: WrenchStamped wrench
                self.server.publish(hw["arm.wrench_topic"], wrench, hw["arm.wrench_type"])
        if hw["hand.state_topic"] and not hand_silent:
            self.server.publish(
                hw["hand.state_topic"],
                {
                    "header": rosmsg.header("", now, ros2),
                    "name": [hw["hand.joint_name"]],
                    "position": [closure],
                    "velocity": [],
                    "effort": [],
                },
                hw["hand.state_type"],
            )
        if hw["glove.source"] == "ros" and mode != "silent":
            stamp_t = 1000.0 if mode == "frozen" else now
            if mode == "nan":
                glove_p = (math.nan, glove_p[1], glove_p[2])
            if mode == "jump":
                glove_p = (glove_p[0] + (1.0 if seq % 2 else 0.0), glove_p[1], glove_p[2])
            self.server.publish(
                hw["glove.pose_topic"],
                {
                    "header": rosmsg.header("tracker", stamp_t, ros2),
                    "pose": {
                        "position": dict(zip("xyz", glove_p)),
                        "orientation": dict(zip("xyzw", glove_q)),
                    },
                },
                hw["glove.pose_type"],
            )

    def close(self) -> None:
        self._stop.set()
        self._thread.join(timeout=2)


#: the profile values that make a test laboratory quick (fast but still speed-limited motions)
QUICK = {
    "limits.max_speed_m_s": 1.0,
    "limits.max_angular_speed_rad_s": 3.0,
    "limits.max_joint_speed_rad_s": 2.0,
    "limits.closure_s": 0.1,
    "outcome.fall_s": 0.1,
    "bridge.connect_timeout_s": 10.0,
}


class Lab:
    """A test bridge, the kinematic laboratory behind it and a RosWorld connected through roslibpy.

    `as_client`: the laboratory is a rosbridge client of the bridge (its driver, hand and
    glove publish and subscribe through it), not the server's own handlers. `bridge`: a real
    rosbridge at (host, port) instead of a test server (the laboratory is then its client).
    `namespace`: every topic under that prefix (ros_lab_client.namespaced). `rate_hz`: how often
    the arm, the hand and the glove publish."""

    def __init__(
        self,
        profile: HardwareProfile | None = None,
        world: bool = True,
        updates: dict | None = None,
        human: Any = None,
        protocol_overrides: dict | None = None,
        *,
        as_client: bool = False,
        bridge: tuple[str, int] | None = None,
        namespace: str = "",
        rate_hz: float = 100.0,
        **world_kw: Any,
    ) -> None:
        from colearn_cli.core.protocol import load_protocol
        from colearn_cli.worlds.hardware import default_profile
        from colearn_cli.worlds.ros import RosWorld
        from tests.worlds.ros_lab_client import BridgeClientLink, namespaced

        #: the test server (None on a real bridge)
        self.server: Any = RosbridgeServer() if bridge is None else None
        host, port = bridge if bridge is not None else ("127.0.0.1", self.server.port)
        base = profile if profile is not None else default_profile()
        self.hw = base.with_values(
            {**QUICK, **(updates or {}), "bridge.host": host, "bridge.port": port}
        )
        if namespace:
            self.hw = namespaced(self.hw, namespace)
        self.link: Any = (
            BridgeClientLink(host, port) if (as_client or bridge is not None) else self.server
        )
        self.robot = KinematicLab(self.link, self.hw, rate_hz=rate_hz)
        # the hand starts out of the workspace, palm down, beside the participant
        self.robot.set_glove_base((0.2, 0.6, 0.3), palm_up=False, jump=True, wait=False)
        self.protocol = load_protocol("thesis").with_overrides(protocol_overrides or {})
        self.person = None
        if human is not None:
            self.person = LabPerson(self.robot, human, float(self.protocol.episode_seconds))
            world_kw.setdefault("task_source", self.person)
        self.world = RosWorld(self.protocol, self.hw, **world_kw) if world else None

    def close(self) -> None:
        if self.person is not None:
            self.person.close()
        if self.world is not None:
            self.world.close()
        self.robot.close()
        if self.link is not self.server:
            self.link.close()
        if self.server is not None:
            self.server.close()


class LabPerson:
    """A simulated participant at the test lab's table: a HumanModel that moves the glove and pulls.

    It is also the world's task source (the stand-in secondary task: running from the reset on).
    What it perceives comes from the lab's ground truth (where the commanded arm is, its
    orientation, the hand closure); what it does moves the glove and pulls the compliant arm:
    a grasp on a closed hand displaces the arm, a pull on a partly open hand slides the
    object out and the hand leaves with it.
    """

    REST = (0.2, 0.6, 0.3)  # beside the participant, out of the workspace
    WAIT = (0.6, 0.0, 0.68)  # in the workspace, below the handover position
    PULL_M = 0.05  # a pull displaces the held arm this far
    CARRY_M = 0.2  # the object taken out of a partly open hand leaves this far with the hand
    CATCH_BELOW_M = 0.06

    def __init__(
        self, lab: KinematicLab, human: Any, episode_seconds: float, tick_s: float = 0.05
    ) -> None:
        self.lab = lab
        self.human = human
        self.episode_seconds = episode_seconds
        self.tick_s = tick_s
        self.t0: float | None = None
        self._rng = np.random.default_rng(0)
        self._stop = threading.Event()
        self._thread = threading.Thread(target=self._run, name="test-lab-person", daemon=True)
        self._thread.start()

    # the task source
    def reset(self) -> None:
        self.human.begin_episode(self._rng)
        self.t0 = time.monotonic()

    def status(self) -> Any:
        from colearn_cli.core.signals import RUNNING, TaskStatus

        return TaskStatus(stage=RUNNING)

    def _perceive(self, t: float, stage: str, own: Any) -> Any:
        from colearn_cli.core.humans import AT_HUMAN, HOME, MOVING, Perception

        hw = self.lab.hw
        with self.lab.lock:
            ee, q, closure = self.lab.ee.copy(), self.lab.ee_q, self.lab.closure
            still = time.monotonic() - self.lab.last_command_t > 0.1
        orientation = None
        for name in ("drop", "serve"):
            if rosmsg.quat_angle(q, hw[f"poses.{name}_orientation"]) < 0.05:
                orientation = name
        if np.linalg.norm(ee - np.array(hw["poses.home_position"])) < 0.02:
            where = HOME
        elif still and orientation is not None:
            where = AT_HUMAN  # arrived, turned for the handover
        else:
            where = MOVING
        return Perception(
            t=t,
            time_left=max(0.0, self.episode_seconds - t),
            robot_location=where,
            robot_orientation=orientation,
            closure=closure,
            object_state="held_by_robot" if closure > 0.2 else "in_air",
            object_falling=False,
            hand_in_ws=own.hand_in_ws,
            palm_up=own.palm_up,
            grasping=own.grasp,
            pulling=own.pull,
            task_stage=stage,
        )

    def _run(self) -> None:
        from colearn_cli.core.humans import AT_HUMAN, Intent

        carrying = reaching = False
        own = Intent()  # what the person knows of their own hand: what they last meant to do
        while not self._stop.wait(self.tick_s):
            # before the reset the person waits at the button (the scripted humans hold their palm)
            t = 0.0 if self.t0 is None else time.monotonic() - self.t0
            p = self._perceive(t, "button" if self.t0 is None else "running", own)
            intent = own = self.human.act(p, t)
            with self.lab.lock:
                ee = self.lab.ee.copy()
            there = p.robot_location == AT_HUMAN
            if not (intent.grasp and there):
                reaching = False
            if not intent.hand_in_ws:
                carrying = False
                self.lab.pull_goal = np.zeros(3)
                goal = self.REST
            elif intent.grasp and there:
                # the hand reaches the object first; only a hand at the object can pull it
                with self.lab.lock:
                    at_object = reaching and self.lab.glove_position == self.lab.glove_goal
                if carrying or (intent.pull and at_object and p.closure <= 0.95):
                    carrying = True  # the object slides out of the partly open hand
                    self.lab.pull_goal = np.zeros(3)
                    goal = (ee[0] + self.CARRY_M, ee[1], ee[2])
                else:
                    self.lab.pull_goal = np.array(
                        [self.PULL_M if intent.pull and at_object else 0.0, 0.0, 0.0]
                    )
                    pulled = ee + self.lab.pull
                    goal = (pulled[0], pulled[1], pulled[2])
                    reaching = True
            elif there and intent.palm_up:
                goal = (ee[0], ee[1], ee[2] - self.CATCH_BELOW_M)
            else:
                goal = self.WAIT
            self.lab.set_glove_base(
                tuple(float(x) for x in goal), palm_up=intent.palm_up, wait=False
            )

    def close(self) -> None:
        self._stop.set()
        self._thread.join(timeout=2)
