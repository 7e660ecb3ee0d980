"""The test laboratory as a rosbridge client: its driver, hand controller and tracker on a bridge.

Behind the project's own test server the laboratory can sit server-side (rosbridge_server.Lab);
behind a real rosbridge it cannot: there the driver, the hand controller and the glove are ROS
nodes, and the laboratory plays them through roslibpy, as one more client of the bridge.
`BridgeClientLink` has the two operations KinematicLab uses (`publish`, `on`), so the same
laboratory runs either way. `namespaced` moves every topic of a profile under a prefix, so a lab
on a real robot's bridge never publishes on, or listens to, the robot's own topics.
"""

from __future__ import annotations

import threading
from collections.abc import Callable
from typing import Any

from colearn_cli.worlds.hardware import HardwareProfile

#: where the laboratory's topics live on a shared bridge
NAMESPACE = "/colearn_lab"

TOPIC_KEYS = (
    "bridge.action_topic",
    "bridge.lock_topic",
    "arm.command_topic",
    "arm.state_topic",
    "arm.wrench_topic",
    "hand.command_topic",
    "hand.state_topic",
    "glove.pose_topic",
    "glove.grasp_topic",
)


def namespaced(hw: HardwareProfile, ns: str = NAMESPACE) -> HardwareProfile:
    """The profile with every topic it uses under `ns` (an unused, empty topic stays empty)."""
    ns = "/" + ns.strip("/")
    return hw.with_values({k: ns + hw[k] for k in TOPIC_KEYS if hw[k]})


class BridgeClientLink:
    """The laboratory's ROS nodes as one roslibpy client of a rosbridge at host:port."""

    def __init__(self, host: str, port: int, timeout: float = 10.0) -> None:
        import roslibpy

        self._roslibpy = roslibpy
        self.ros = roslibpy.Ros(host=host, port=port)
        self.ros.run(timeout=timeout)
        self._publishers: dict[str, Any] = {}
        self._subscribers: list[Any] = []
        self._lock = threading.Lock()

    def publish(self, topic: str, msg: dict, msg_type: str = "") -> None:
        """Publish as the node that owns `topic` (advertised with `msg_type` on first use)."""
        with self._lock:
            t = self._publishers.get(topic)
            if t is None:
                t = self._roslibpy.Topic(self.ros, topic, msg_type, queue_size=100)
                t.advertise()
                self._publishers[topic] = t
        t.publish(self._roslibpy.Message(msg))

    def on(
        self, topic: str, handler: Callable[[dict], None], msg_type: str = "", node: str = ""
    ) -> None:
        """Subscribe as the driver of `topic` (rosapi lists the bridge's node, not `node`)."""
        t = self._roslibpy.Topic(self.ros, topic, msg_type)
        t.subscribe(lambda m: handler(dict(m)))
        self._subscribers.append(t)

    def close(self) -> None:
        closed = threading.Event()
        self.ros.on("close", lambda *_: closed.set())
        for t in [*self._publishers.values(), *self._subscribers]:
            try:
                if t.is_subscribed:
                    t.unsubscribe()
                if t.is_advertised:
                    t.unadvertise()
            except Exception:
                pass
        try:
            self.ros.factory.stopTrying()
            if self.ros.is_connected:
                self.ros.close(timeout=1.0)
                closed.wait(1.0)
        except Exception:
            pass
