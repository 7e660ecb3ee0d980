"""The hand adapter: the qb SoftHand's closure, commanded as a trajectory and read from its state.

Its interface to the world: `command(closure, kind)`, `closure()` (measured when the hand state
is read, else the target), `settled(t)` and the callback `on_state`. Every closure it reads (or,
without a reading, commands) is queued for the outcome's judge (frames.py).
"""

from __future__ import annotations

import threading
from collections import deque
from collections.abc import Callable

from colearn_cli.worlds import rosmsg
from colearn_cli.worlds.hardware import HardwareProfile
from colearn_cli.worlds.ros.bridge import Publish
from colearn_cli.worlds.ros.feed import Feed
from colearn_cli.worlds.ros.frames import CLOSURE, Frames
from colearn_cli.worlds.watchdog import HAND


class Hand:
    def __init__(
        self,
        hw: HardwareProfile,
        feed: Feed,
        lock: threading.RLock,
        clock: Callable[[], float],
        commands: deque,
        speed: float = 1.0,
        frames: Frames | None = None,
    ) -> None:
        self.frames = frames if frames is not None else Frames()
        self.hw = hw
        self.feed = feed
        self.lock = lock
        self.clock = clock
        self.commands = commands
        self.speed = speed
        self.publish: Publish | None = None
        self.measured: float | None = None
        self.target = 1.0
        self.done_at = 0.0

    def on_state(self, msg: dict) -> None:
        t = self.clock()
        try:
            closure, stamp = rosmsg.read_closure(msg, self.hw["hand.joint_name"])
        except rosmsg.MessageError as exc:
            self.feed.lost(HAND, t, f"unreadable message ({exc})")
            return
        if self.feed.feed(HAND, t, (closure,), stamp=stamp) is None:
            measured = min(1.0, max(0.0, closure))
            with self.lock:
                self.measured = measured
            self.frames.add(CLOSURE, t, measured, stamp)

    def closure(self) -> float:
        with self.lock:
            return self.measured if self.measured is not None else self.target

    def settled(self, t: float) -> bool:
        """The commanded closure has had its time and, with a hand state, is measured."""
        with self.lock:
            done = t >= self.done_at
            if self.hw["hand.state_topic"] and self.measured is not None:
                done = done and abs(self.measured - self.target) <= 0.05
            return done

    def command(self, closure: float, kind: str = "hand") -> None:
        now_closure = self.closure()
        seconds = max(
            0.05, abs(closure - now_closure) * float(self.hw["limits.closure_s"]) / self.speed
        )
        msg = rosmsg.hand_command(
            self.hw["hand.command_type"], self.hw["hand.joint_name"], closure, seconds
        )
        assert self.publish is not None
        self.publish(msg)
        t = self.clock()
        self.commands.append((t, kind, msg))
        with self.lock:
            self.target = closure
            self.done_at = t + seconds
            unread = self.measured is None
        if unread:  # closure() gives the target until the hand state is read: so does the judge
            self.frames.add(CLOSURE, t, closure)
