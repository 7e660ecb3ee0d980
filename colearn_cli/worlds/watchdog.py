"""The watchdog of the real robot: quiet, stale, NaN or jumping sensor streams trip it, once.

A study tool is not a safety system: the robot controller's own limits and its emergency stop
stay in charge. The watchdog is there so that colearn never keeps commanding motion from data
it cannot trust. When a stream (the glove tracking, the arm state, the hand state, the bridge)
has brought no fresh message for longer than `quiet_limit_s`, or a message holds NaN, or a
position jumps further between two messages than the profile allows, the watchdog trips: the
world commands a stop / hold at once and raises WorldError(cause) at its next call, and it
stays tripped until the experimenter resets the world. Motion never restarts by itself.

`Watchdog` is pure bookkeeping over explicit times (testable without threads); `Guard` is the
thread that looks at it at the sensor rate and wakes at once when a feed trips it.
"""

from __future__ import annotations

import math
import threading
import time
from collections.abc import Callable, Iterable, Sequence
from dataclasses import dataclass, field

TRACKING = "tracking"
ROBOT = "robot state"
HAND = "hand state"
BRIDGE = "bridge"


@dataclass(frozen=True, slots=True)
class Trip:
    """Why and when the watchdog tripped (monotonic seconds)."""

    cause: str
    stream: str
    detected_at: float
    last_fresh_at: float | None  # the last trustworthy message on that stream
    stop_commanded_at: float | None = None

    def with_stop(self, t: float) -> Trip:
        return Trip(self.cause, self.stream, self.detected_at, self.last_fresh_at, t)

    @property
    def stop_delay_s(self) -> float | None:
        """From detection to the stop command."""
        return None if self.stop_commanded_at is None else self.stop_commanded_at - self.detected_at


@dataclass
class _Stream:
    name: str
    required: bool = True
    last_fresh: float | None = None
    last_stamp: float | None = None
    last_position: tuple[float, ...] | None = None
    max_jump: float | None = None
    stale_since_fresh: int = 0
    invalid_since_fresh: int = 0
    messages: int = 0


@dataclass
class Watchdog:
    """Freshness of every stream; `check(now)` says whether one has gone quiet."""

    quiet_limit_s: float = 0.3
    tracking_invalid_trips: bool = True
    streams: dict[str, _Stream] = field(default_factory=dict)
    trip: Trip | None = None
    armed: bool = False

    def add(self, name: str, max_jump: float | None = None, required: bool = True) -> None:
        self.streams[name] = _Stream(name, required=required, max_jump=max_jump)

    def arm(self, now: float) -> None:
        """Start judging: every stream counts as fresh now (the world has just seen them all)."""
        self.armed = True
        for s in self.streams.values():
            if s.last_fresh is None or s.last_fresh < now:
                s.last_fresh = now

    def disarm(self) -> None:
        self.armed = False

    def clear(self) -> None:
        """The experimenter has looked: forget the trip (the world re-arms on reset)."""
        self.trip = None

    def feed(
        self,
        name: str,
        t: float,
        values: Iterable[float] = (),
        *,
        stamp: float | None = None,
        position: Sequence[float] | None = None,
        valid: bool = True,
    ) -> Trip | None:
        """One message on a stream at monotonic time `t`. Returns the trip it caused, if any.

        `stamp` is the sender's own time or frame number: a message whose stamp does not
        advance is stale (it keeps the stream alive in appearance only). `valid` False is a
        tracker frame without the tracking-valid flag. NaN anywhere trips at once; so does a
        `position` further from the previous one than the stream's `max_jump`.
        """
        s = self.streams[name]
        s.messages += 1
        numbers = list(values) + (list(position) if position is not None else [])
        if any(not math.isfinite(x) for x in numbers):
            return self._trip(f"{name}: NaN or infinite value in a message", name, t, s.last_fresh)
        if stamp is not None and s.last_stamp is not None and stamp <= s.last_stamp:
            s.stale_since_fresh += 1
            return None
        if stamp is not None:
            s.last_stamp = stamp
        if not valid:
            s.invalid_since_fresh += 1
            if self.tracking_invalid_trips:
                return None
        elif position is not None:
            p = tuple(float(x) for x in position)
            if s.max_jump is not None and s.last_position is not None:
                jump = math.dist(p, s.last_position)
                if jump > s.max_jump:
                    s.last_position = p
                    return self._trip(
                        f"{name}: jumped {jump:.3f} m between two messages (limit {s.max_jump:g} m)",
                        name,
                        t,
                        s.last_fresh,
                    )
            s.last_position = p
        s.last_fresh = t
        s.stale_since_fresh = 0
        s.invalid_since_fresh = 0
        return None

    def lost(self, name: str, t: float, why: str) -> Trip | None:
        """A stream is gone for certain (the bridge closed): trip at once."""
        return self._trip(
            f"{name}: {why}",
            name,
            t,
            self.streams[name].last_fresh if name in self.streams else None,
        )

    def next_deadline(self) -> float | None:
        """The earliest time at which a stream would be quiet for too long."""
        if not self.armed or self.trip is not None:
            return None
        times = [
            s.last_fresh + self.quiet_limit_s
            for s in self.streams.values()
            if s.required and s.last_fresh is not None
        ]
        return min(times) if times else None

    def check(self, now: float) -> Trip | None:
        """Trip if a required stream has had no fresh message for longer than the limit."""
        if self.trip is not None:
            return self.trip
        if not self.armed:
            return None
        for s in self.streams.values():
            if not s.required or s.last_fresh is None:
                continue
            quiet = now - s.last_fresh
            if quiet > self.quiet_limit_s:
                if s.stale_since_fresh:
                    why = f"stale: {s.stale_since_fresh} frames repeated an old stamp"
                elif s.invalid_since_fresh:
                    why = "tracking invalid (rigid body not seen)"
                else:
                    why = "quiet"
                return self._trip(
                    f"{s.name}: {why} for {quiet * 1000:.0f} ms (limit {self.quiet_limit_s * 1000:.0f} ms)",
                    s.name,
                    now,
                    s.last_fresh,
                )
        return None

    def _trip(self, cause: str, stream: str, t: float, last_fresh: float | None) -> Trip | None:
        if not self.armed:
            return None
        if self.trip is None:
            self.trip = Trip(cause, stream, t, last_fresh)
        return self.trip


class Guard:
    """The watchdog's thread: looks at the sensor rate and at every deadline, stops on a trip.

    `on_trip(trip)` must command the stop / hold and return the monotonic time it did so; it is
    called once per trip, from this thread. Feeds that trip (NaN, jump, a closed bridge) call
    `poke()` so that the stop does not wait for the next tick.
    """

    def __init__(
        self,
        watchdog: Watchdog,
        on_trip: Callable[[Trip], float],
        period_s: float = 0.01,
        clock: Callable[[], float] = time.monotonic,
    ) -> None:
        self.watchdog = watchdog
        self.on_trip = on_trip
        self.period_s = period_s
        self.clock = clock
        self.lock = threading.RLock()
        self.stopped: Trip | None = None
        self._wake = threading.Event()
        self._halt = threading.Event()
        self._thread = threading.Thread(target=self._run, name="colearn-watchdog", daemon=True)
        self._thread.start()

    def poke(self) -> None:
        self._wake.set()

    def _run(self) -> None:
        while not self._halt.is_set():
            now = self.clock()
            with self.lock:
                # the stop goes out under the lock, so that a reset cannot slip between the
                # trip and its stop and find the arm halted afterwards
                trip = self.watchdog.check(now)
                if trip is not None and self.stopped is None:
                    t_stop = self.on_trip(trip)
                    self.stopped = trip.with_stop(t_stop)
                    self.watchdog.trip = self.stopped
                deadline = self.watchdog.next_deadline()
            wait = self.period_s
            if deadline is not None:
                # wake just after the deadline, so a quiet stream is caught at once
                wait = max(0.0005, min(wait, deadline - self.clock() + 0.0005))
            self._wake.wait(wait)
            self._wake.clear()

    def reset(self) -> None:
        with self.lock:
            self.watchdog.clear()
            self.stopped = None

    def close(self) -> None:
        self._halt.set()
        self._wake.set()
        self._thread.join(timeout=1.0)
