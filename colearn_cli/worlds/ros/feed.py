"""How the arm, hand and glove adapters report what they receive to the watchdog."""

from __future__ import annotations

from collections import deque
from collections.abc import Callable, Iterable, Sequence

from colearn_cli.worlds.watchdog import Guard, Trip, Watchdog


class Feed:
    """Messages go to the watchdog under the guard's lock, and a message that trips it (NaN, a
    jump, an unreadable message, a closed bridge) wakes the guard so that the stop goes out at
    once. `t` is the time the message was received (taken by the adapter's callback, on the
    bridge's receive thread, before anything else is done with the message)."""

    def __init__(self, watchdog: Watchdog, guard: Guard, clock: Callable[[], float]) -> None:
        self.watchdog = watchdog
        self.guard = guard
        self.clock = clock
        #: (stream, receipt time) of the latest messages: what the receive path kept up with
        self.receipts: deque[tuple[str, float]] = deque(maxlen=20000)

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
        self.receipts.append((name, t))
        with self.guard.lock:
            trip = self.watchdog.feed(name, t, values, stamp=stamp, position=position, valid=valid)
        if trip is not None:
            self.guard.poke()
        return trip

    def lost(self, name: str, t: float, why: str) -> Trip | None:
        with self.guard.lock:
            trip = self.watchdog.lost(name, t, why)
        if trip is not None:
            self.guard.poke()
        return trip
