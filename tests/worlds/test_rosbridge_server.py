"""The test rosbridge server itself: it leaves nothing behind when it closes, and it routes between
its clients as a ROS 1 graph routes for rosbridge's one node (checked against a real master)."""

from __future__ import annotations

import base64
import gc
import json
import logging
import os
import shutil
import socket
import subprocess
import time

import pytest

from tests.worlds.rosbridge_server import RosbridgeServer


def test_closing_the_server_leaves_no_pending_task(caplog):
    """Its queue deliverer runs forever; left pending, asyncio printed "Task was destroyed but
    it is pending! ... RosbridgeServer._deliver()" at the end of every test run."""
    caplog.set_level(logging.ERROR, logger="asyncio")
    server = RosbridgeServer()
    assert server.port > 0
    server.close()
    del server
    gc.collect()
    assert not [r for r in caplog.records if "destroyed but it is pending" in r.getMessage()]


# ---------------------------------------------------------------- routing as ROS 1 routes
ROS_PYTHON = "/usr/bin/python3"  # Debian's python3-rospy installs for the system Python

#: the three routing facts, from a ROS 1 node named as rosbridge's (its clients share it)
ROS_FACTS = r"""
import json, time, rospy, rosgraph
from std_msgs.msg import String
from geometry_msgs.msg import PoseStamped
rospy.init_node("rosbridge_websocket", disable_signals=True)
got = []
rospy.Subscriber("/probe/sub_only", PoseStamped, lambda m: None)
pub = rospy.Publisher("/probe/both", String, queue_size=10)
rospy.Subscriber("/probe/both", String, lambda m: got.append(m.data))
deadline = time.time() + 5
while not got and time.time() < deadline:
    pub.publish(String(data="x"))
    time.sleep(0.05)
master = rosgraph.Master("/probe")
print(json.dumps({
    "type of a topic only subscribed": dict(master.getTopicTypes()).get("/probe/sub_only"),
    "the publisher gets its own": bool(got),
    "subscribers": dict(master.getSystemState()[1]).get("/probe/sub_only"),
}))
"""


def _ros1_facts(home: object) -> dict:
    rosmaster = shutil.which("rosmaster")
    if rosmaster is None or not os.path.exists(ROS_PYTHON):
        pytest.skip("no ROS 1 master here (Debian: apt-get install ros-core python3-rospy)")
    if subprocess.run([ROS_PYTHON, "-c", "import rospy"], capture_output=True).returncode:
        pytest.skip(f"{ROS_PYTHON} cannot import rospy (Debian: apt-get install python3-rospy)")
    s = socket.socket()
    s.bind(("127.0.0.1", 0))
    port = s.getsockname()[1]
    s.close()
    env = {
        **os.environ,
        "ROS_MASTER_URI": f"http://127.0.0.1:{port}",
        "ROS_IP": "127.0.0.1",
        "ROS_HOME": str(home),  # its logs go there, not to ~/.ros
    }
    env.pop("PYTHONPATH", None)
    master = subprocess.Popen(
        [rosmaster, "--core", "-p", str(port)],
        env=env,
        stdout=subprocess.DEVNULL,
        stderr=subprocess.DEVNULL,
    )
    try:
        out = subprocess.run(
            [ROS_PYTHON, "-c", ROS_FACTS], env=env, capture_output=True, text=True, timeout=30
        )
        assert out.returncode == 0, out.stderr
        return json.loads(out.stdout.strip().splitlines()[-1])
    finally:
        master.terminate()
        master.wait(5)


def _server_facts() -> dict:
    from colearn_cli.worlds.ros.bridge import RoslibpyBridge

    server = RosbridgeServer()
    b = RoslibpyBridge("127.0.0.1", server.port)
    try:
        got: list[dict] = []
        b.subscribe("/probe/sub_only", "geometry_msgs/PoseStamped", lambda m: None)
        publish = b.publisher("/probe/both", "std_msgs/String")
        b.subscribe("/probe/both", "std_msgs/String", got.append)
        for _ in range(100):
            publish({"data": "x"})
            if got:
                break
            time.sleep(0.05)
        return {
            "type of a topic only subscribed": (b.topics() or {}).get("/probe/sub_only"),
            "the publisher gets its own": bool(got),
            "subscribers": b.subscribers("/probe/sub_only"),
        }
    finally:
        b.close()
        server.close()


def test_the_server_routes_between_clients_as_a_ros_1_graph_does(tmp_path):
    """rosbridge's clients are one ROS 1 node: what the master and rospy do with that node is
    what the bridge does with its clients. Checked against a real master and rospy (Debian's
    ROS 1) where they are installed: a topic only subscribed has the subscriber's type (so a
    client's subscribe fixes it), a node hears what it publishes, and every subscription is
    the bridge node's."""
    ros = _ros1_facts(tmp_path)
    assert ros == {
        "type of a topic only subscribed": "geometry_msgs/PoseStamped",
        "the publisher gets its own": True,
        "subscribers": ["/rosbridge_websocket"],
    }
    assert _server_facts() == ros


# ---------------------------------------------------------------- one client's pace is its own
def _never_reading_subscriber(port: int, topic: str) -> socket.socket:
    """A websocket client that subscribes to `topic` and then reads nothing: the bridge's writes
    to it fill its socket's buffers (a client process starved of CPU, or one that hung)."""
    s = socket.create_connection(("127.0.0.1", port))
    s.setsockopt(socket.SOL_SOCKET, socket.SO_RCVBUF, 4096)
    key = base64.b64encode(os.urandom(16)).decode()
    s.sendall(
        (
            f"GET / HTTP/1.1\r\nHost: 127.0.0.1:{port}\r\nUpgrade: websocket\r\n"
            f"Connection: Upgrade\r\nSec-WebSocket-Key: {key}\r\nSec-WebSocket-Version: 13\r\n\r\n"
        ).encode()
    )
    head = b""
    while b"\r\n\r\n" not in head:
        head += s.recv(1)
    payload = json.dumps({"op": "subscribe", "topic": topic, "type": "std_msgs/String"}).encode()
    assert len(payload) < 126
    mask = os.urandom(4)
    frame = bytes([0x81, 0x80 | len(payload)]) + mask  # a text frame, masked as from a client
    s.sendall(frame + bytes(b ^ mask[i % 4] for i, b in enumerate(payload)))
    return s


def test_a_client_that_stops_reading_holds_back_no_other_client():
    """rosbridge gives each client its own websocket handler: a message is queued on that
    client's connection (send_message: IOLoop.add_callback(write_message), in order), so a
    client that reads slowly falls behind alone. This server awaited each subscriber's send in
    turn: behind a client that had stopped reading (the test process's own world, starved by
    a deliberate load) the robot process got nothing, then a backlog of old messages in
    reverse order, and its watchdog tripped on 'stale' frames (1 run in 7 of
    test_a_busy_study_process_does_not_starve_the_robot_process). Before the fix the reader
    here got 59 of 150 messages whenever a stalled client came first in the server's set."""
    from websockets.sync.client import connect

    server = RosbridgeServer()
    stalled: list[socket.socket] = []
    try:
        stalled = [_never_reading_subscriber(server.port, "/big") for _ in range(6)]
        with connect(f"ws://127.0.0.1:{server.port}") as reader:
            reader.send(json.dumps({"op": "subscribe", "topic": "/big", "type": "std_msgs/String"}))
            deadline = time.monotonic() + 10
            while server.subscribers("/big") < 7:
                assert time.monotonic() < deadline, "the subscriptions did not arrive"
                time.sleep(0.01)
            n, payload = 150, "x" * 65_536  # about 10 MB to each client: more than its buffers
            for i in range(n):
                server.publish("/big", {"data": f"{i} {payload}"})
            got: list[int] = []
            try:
                while len(got) < n:
                    got.append(int(json.loads(reader.recv(timeout=10))["msg"]["data"].split()[0]))
            except TimeoutError:
                pass
        assert got == list(range(n)), f"the reader got {len(got)} of {n} messages"
    finally:
        for s in stalled:
            s.close()
        server.close()
