"""The watchdog's stops in the ROS world: the stop itself, its record, and the experimenter's say.

A trip commands the hold at once (from the guard's thread) and is recorded with the time the stop
went out; the world then raises WorldError(cause) at its next call. Nothing moves again until the
experimenter acknowledges: reset() waits for it (or, with `wait_for_acknowledge` False, raises
the cause so that the study loop pauses in plain sight).
"""

from __future__ import annotations

import threading
import time
from collections.abc import Callable
from typing import Any

from colearn_cli.worlds.base import WorldError
from colearn_cli.worlds.hardware import HardwareProfile
from colearn_cli.worlds.ros.topics import preflight
from colearn_cli.worlds.watchdog import HAND, ROBOT, TRACKING, Guard, Trip, Watchdog


class Stops:
    def __init__(
        self,
        watchdog: Watchdog,
        hw: HardwareProfile,
        clock: Callable[[], float],
        hold: Callable[[str], float],
    ) -> None:
        self.watchdog = watchdog
        self.hw = hw
        self.clock = clock
        self.hold = hold
        self.log: list[Trip] = []
        self.awaiting: str | None = None  # a watchdog cause the experimenter has not acknowledged
        #: rosbridge refused one of the profile's topics (a wrong type): nothing moves again,
        #: whatever the experimenter says; the profile must be fixed
        self.refused: str | None = None
        self.checked = False  # the robot lock and the types (preflight)
        self.acknowledged = threading.Event()
        #: True: reset() waits (the arm still) until acknowledge(). False (colearn run): reset()
        #: raises WorldError("watchdog: ...") instead, so that the study loop pauses in plain
        #: sight and the runner calls acknowledge() when the experimenter resumes.
        self.wait_for_acknowledge = True
        period = 1.0 / float(hw["watchdog.sensor_rate_hz"])
        self.guard = Guard(watchdog, self._on_trip, period_s=period, clock=clock)

    def _on_trip(self, trip: Trip) -> float:
        t = self.hold("watchdog_stop")
        self.log.append(trip.with_stop(t))
        self.acknowledged.clear()
        self.awaiting = trip.cause
        return t

    @property
    def awaiting_experimenter(self) -> str | None:
        cause = self.awaiting
        return None if cause is None or self.acknowledged.is_set() else cause

    def preflight(self, robot_lock: Any, bridge: Any) -> None:
        """Before the first motion, and before `colearn run` writes anything: no other colearn
        holds the robot, every topic has the profile's type (rosapi; once), and rosbridge refused
        none of the profile's topics (a bridge that sends v2 status messages: rosbridge_suite only
        logs its refusals, so rosapi's types are the check that counts). Status replies come on
        the same socket before the answer to the rosapi call the type check makes."""
        if not self.checked:
            preflight(robot_lock, bridge, self.hw)
            self.checked = True
        if self.refused is not None:
            raise WorldError(self.refused)

    def refuse(self, cause: str) -> None:
        if self.refused is None:
            self.refused = cause
            self.hold("refused")

    def raise_if_tripped(self) -> None:
        if self.refused is not None:
            raise WorldError(self.refused)
        with self.guard.lock:
            trip = self.guard.stopped or self.watchdog.trip
        if trip is None:
            return
        if self.guard.stopped is None:
            # tripped between the guard's looks: make sure the stop is out before raising
            deadline = self.clock() + 1.0
            while self.guard.stopped is None and self.clock() < deadline:
                self.guard.poke()
                time.sleep(0.001)
        cause = f"watchdog: {trip.cause}"
        stopped = self.guard.stopped
        delay = stopped.stop_delay_s if stopped is not None else None
        limit = float(self.hw["watchdog.stop_within_s"])
        if delay is not None and delay > limit:
            # said, not hidden: the machine was too busy to stop within the profile's limit
            cause += (
                f" (stop sent {delay * 1000:.0f} ms after detection, over the "
                f"{limit * 1000:.0f} ms limit)"
            )
        raise WorldError(cause)

    def clear_for_reset(self, closed: Callable[[], bool]) -> None:
        """Before a reset moves anything: wait for (or demand) the experimenter's acknowledgement
        of an earlier stop, then forget the trip and stop judging until the streams are fresh."""
        if self.refused is not None:
            raise WorldError(self.refused)
        if (
            self.awaiting is not None
            and not self.wait_for_acknowledge
            and not self.acknowledged.is_set()
        ):
            raise WorldError(
                f"watchdog: {self.awaiting} (the robot stays stopped until the experimenter resumes)"
            )
        while self.awaiting is not None and not self.acknowledged.wait(0.1):
            if closed():
                raise WorldError(
                    f"closed while waiting for the experimenter after: {self.awaiting}"
                )
        self.awaiting = None
        with self.guard.lock:
            self.guard.stopped = None
            self.watchdog.clear()
            self.watchdog.disarm()

    def arm(self) -> None:
        with self.guard.lock:
            self.watchdog.arm(self.clock())

    def wait_for_streams(
        self, wait_s: float, connected: Callable[[], bool], has_arm_state: Callable[[], bool]
    ) -> None:
        """Every required stream must have brought a fresh message since now before the arm moves
        (after a dropped bridge, old messages say nothing about the present)."""
        since = self.clock()
        deadline = since + wait_s
        while not connected():
            if self.clock() > deadline:
                raise WorldError(
                    f"rosbridge is not connected (waited {wait_s:g} s); is rosbridge running?"
                )
            time.sleep(0.02)
        hw = self.hw
        while True:
            with self.guard.lock:
                silent = [
                    s.name
                    for s in self.watchdog.streams.values()
                    if s.required and (s.last_fresh is None or s.last_fresh < since)
                ]
            if not has_arm_state() and ROBOT not in silent:
                silent.append(ROBOT)
            if not silent:
                return
            if self.clock() > deadline:
                topics = {
                    TRACKING: hw["glove.pose_topic"] if hw["glove.source"] == "ros" else "NatNet",
                    ROBOT: hw["arm.state_topic"],
                    HAND: hw["hand.state_topic"],
                }
                names = ", ".join(f"{n} ({topics.get(n, n)})" for n in silent)
                raise WorldError(f"no valid messages within {wait_s:g} s from: {names}")
            time.sleep(0.005)

    def close(self) -> None:
        self.guard.close()
