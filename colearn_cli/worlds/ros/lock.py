"""The robot lock: one commanding colearn per robot, held on the ROS side.

The colearn that commands the robot claims it on `bridge.lock_topic` (std_msgs/String, a JSON
claim: owner and since) ten times a second for as long as its world is open. Before its first
motion a world must have listened for LISTEN_S; if it heard another owner's claim within
STALE_S, it is refused in one line. Two that start together both hear the other: the older claim
(then the smaller owner id) keeps the robot, the other is refused.
"""

from __future__ import annotations

import json
import os
import socket
import threading
import time
import uuid
from collections.abc import Callable

from colearn_cli.worlds.hardware import HardwareProfile
from colearn_cli.worlds.ros.bridge import Bridge

PERIOD_S = 0.1
LISTEN_S = 0.25
STALE_S = 0.5


class RobotLock:
    def __init__(self, bridge: Bridge, hw: HardwareProfile) -> None:
        self.topic = hw["bridge.lock_topic"]
        self.url = f"ws://{hw['bridge.host']}:{hw['bridge.port']}"
        self.owner = f"{socket.gethostname()}:{os.getpid()}:{uuid.uuid4().hex[:8]}"
        self.since = time.time()
        self.started = time.monotonic()
        self._others: dict[str, tuple[float, float]] = {}  # owner -> (since, heard at)
        self._lock = threading.Lock()
        self._halt = threading.Event()
        self._publish: Callable[..., None] | None = None
        if not self.topic:
            return
        string_type = (
            "std_msgs/msg/String" if "/msg/" in hw["arm.state_type"] else "std_msgs/String"
        )
        bridge.subscribe(self.topic, string_type, self._on_claim)
        self._publish = bridge.publisher(self.topic, string_type)
        self._thread = threading.Thread(target=self._claim, name="colearn-lock", daemon=True)
        self._thread.start()

    def _on_claim(self, msg: dict) -> None:
        try:
            claim = json.loads(str(msg.get("data", "")))
            owner, since = str(claim["owner"]), float(claim["since"])
        except (ValueError, KeyError, TypeError):
            return
        if owner != self.owner:
            with self._lock:
                self._others[owner] = (since, time.monotonic())

    def _claim(self) -> None:
        data = json.dumps({"owner": self.owner, "since": self.since})
        while not self._halt.wait(0.0 if self._publish is None else PERIOD_S):
            if self._publish is not None:
                try:
                    self._publish({"data": data})
                except Exception:
                    pass

    def refusal(self) -> str | None:
        """Why this colearn may not command the robot (another one holds it), else None. Waits
        until it has listened for LISTEN_S since it was made."""
        if not self.topic:
            return None
        wait = LISTEN_S - (time.monotonic() - self.started)
        if wait > 0:
            time.sleep(wait)
        now = time.monotonic()
        with self._lock:
            holders = [
                (since, owner)
                for owner, (since, heard) in self._others.items()
                if now - heard <= STALE_S
            ]
        older = [h for h in holders if h < (self.since, self.owner)]
        if not older:
            return None
        return (
            f"another colearn commands this robot through {self.url} ({older[0][1]} claims it on "
            f"{self.topic}); only one at a time: stop that run first"
        )

    def close(self) -> None:
        self._halt.set()
