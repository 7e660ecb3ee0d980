"""Clocks: everything that waits asks one; headless runs use SimClock and take no wall time."""

from __future__ import annotations

import time
from abc import ABC, abstractmethod
from collections.abc import Callable


class Clock(ABC):
    """Monotonic seconds plus the wall clock for records."""

    @abstractmethod
    def now(self) -> float:
        """Monotonic seconds (simulated or real)."""

    @abstractmethod
    def sleep_until(self, deadline: float) -> None:
        """Wait until now() >= deadline."""

    def wall(self) -> float:
        """Seconds since the epoch, for timestamps a person reads."""
        return time.time()


class RealClock(Clock):
    """time.monotonic; waiting is deadline based, never a sum of sleeps."""

    def now(self) -> float:
        return time.monotonic()

    def sleep_until(self, deadline: float) -> None:
        while True:
            left = deadline - time.monotonic()
            if left <= 0:
                return
            time.sleep(min(left, 0.05))


class SimClock(Clock):
    """Simulated time that moves only when told; its wall clock is derived from a fixed origin
    so that a seeded simulated study writes identical rows."""

    def __init__(self, start: float = 0.0, wall_origin: float = 1_700_000_000.0) -> None:
        self.t = start
        self.wall_origin = wall_origin

    def now(self) -> float:
        return self.t

    def sleep_until(self, deadline: float) -> None:
        if deadline > self.t:
            self.t = deadline

    def advance(self, dt: float) -> None:
        self.t += dt

    def wall(self) -> float:
        return self.wall_origin + self.t


class ScaledClock(Clock):
    """Real time sped up (or slowed) by a factor, for watching a simulated human live."""

    def __init__(self, speed: float = 1.0) -> None:
        if speed <= 0:
            raise ValueError("speed must be > 0")
        self.speed = speed
        self._t0 = time.monotonic()

    def now(self) -> float:
        return (time.monotonic() - self._t0) * self.speed

    def sleep_until(self, deadline: float) -> None:
        while True:
            left = (deadline - self.now()) / self.speed
            if left <= 0:
                return
            time.sleep(min(left, 0.05))


class SetClock:
    """The set clock: a deadline on a monotonic time source, moved on by pauses.

    `now` is any monotonic function (a RealClock's, or a simulated world's time). Time spent
    paused does not count; `elapsed_s` lets a resumed set start with the time it had used.
    """

    def __init__(self, length_s: float, now: Callable[[], float], elapsed_s: float = 0.0) -> None:
        self.length_s = length_s
        self._now = now
        self.deadline = now() + length_s - elapsed_s
        self.paused_at: float | None = None

    def left(self) -> float:
        t = self.paused_at if self.paused_at is not None else self._now()
        return max(0.0, self.deadline - t)

    def elapsed(self) -> float:
        return self.length_s - self.left()

    def expired(self) -> bool:
        return self.paused_at is None and self._now() >= self.deadline

    def pause(self) -> None:
        if self.paused_at is None:
            self.paused_at = self._now()

    def resume(self) -> None:
        if self.paused_at is not None:
            self.deadline += self._now() - self.paused_at
            self.paused_at = None

    @property
    def paused(self) -> bool:
        return self.paused_at is not None
