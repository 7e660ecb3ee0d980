"""The test rosbridge server itself: it leaves nothing behind when it closes, and it routes between
its clients as a ROS 1 graph routes for rosbridge's one node (checked against a real master)."""

from __future__ import annotations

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
