"""Speed-limited straight motions and the pace of their set-points (limits over time, not per tick)."""

from __future__ import annotations

import math
from collections import deque
from dataclasses import dataclass

from colearn_cli.worlds import rosmsg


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
