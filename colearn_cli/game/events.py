"""The game link's event log: every message and connection event as one row, bounded.

Rows have the columns of `EVENT_COLUMNS` (the store's game_events table). The log is what a
flood must not grow without bound: events not yet drained are capped at `MAX_PENDING_EVENTS`
(beyond it a game's messages are counted, not kept), drained ones are kept only as a short
`HISTORY`, and of the lines that are refused (invalid, out of order, out of range, over the
rate) the first `SAMPLE` of each connection are logged in full and the rest counted, the
counts logged as one `suppressed` row when the connection ends or an episode does.
"""

from __future__ import annotations

import json
import threading
from collections import Counter
from collections.abc import Callable
from typing import Any, Final

#: the columns of one logged game event (the store's game_events table, game_events.csv)
EVENT_COLUMNS: Final = ("participant", "episode", "seq", "type", "t_monotonic", "t_wall", "payload")
#: events logged and not yet drained that the log holds at most (a drain after every episode)
MAX_PENDING_EVENTS: Final = 5000
#: drained events kept for `events` / `events_for`
HISTORY: Final = 2000
#: refused lines of one connection logged in full; the rest are counted
SAMPLE: Final = 20
SUPPRESSED: Final = "suppressed"  # the counts of refused lines not logged in full

Listener = Callable[[dict[str, Any]], None]


class EventLog:
    """Thread-safe, bounded, in order (`seq`)."""

    def __init__(self, participant: str) -> None:
        self.participant = participant
        self._lock = threading.RLock()
        self._events: list[dict[str, Any]] = []
        self._drained = 0  # events[:_drained] were handed out by drain()
        self._seq = 0
        self._listeners: list[Listener] = []
        self.dropped = 0  # events not kept because MAX_PENDING_EVENTS were waiting

    def subscribe(self, listener: Listener) -> None:
        self._listeners.append(listener)

    def add(
        self,
        type_: str,
        episode: int | None,
        t_mono: float,
        t_wall: float,
        payload: dict[str, Any],
        *,
        essential: bool = True,
    ) -> dict[str, Any] | None:
        """Log one event; a non-essential one (what a game sent) is dropped and counted while
        MAX_PENDING_EVENTS wait to be drained. Returns the event (None if dropped)."""
        with self._lock:
            if not essential and len(self._events) - self._drained >= MAX_PENDING_EVENTS:
                self.dropped += 1
                return None
            self._seq += 1
            event = {
                "participant": self.participant,
                "episode": episode,
                "seq": self._seq,
                "type": type_,
                "t_monotonic": t_mono,
                "t_wall": t_wall,
                "payload": json.dumps(payload, separators=(",", ":"), sort_keys=True),
            }
            self._events.append(event)
        for listener in list(self._listeners):
            _quietly(listener, event)
        return event

    @property
    def events(self) -> list[dict[str, Any]]:
        with self._lock:
            return list(self._events)

    def events_for(self, episode: int) -> list[dict[str, Any]]:
        with self._lock:
            return [e for e in self._events if e["episode"] == episode]

    def drain(self) -> list[dict[str, Any]]:
        """Every event logged since the last drain, in order; older drained ones beyond
        HISTORY are forgotten."""
        with self._lock:
            fresh = self._events[self._drained :]
            self._drained = len(self._events)
            cut = max(0, self._drained - HISTORY)
            if cut:
                del self._events[:cut]
                self._drained -= cut
            return fresh

    @property
    def held(self) -> int:
        """Events the log holds now (bounded by HISTORY + MAX_PENDING_EVENTS + essentials)."""
        with self._lock:
            return len(self._events)


class Sampler:
    """Which refused lines of one connection are logged in full: the first SAMPLE; the rest
    are counted by kind until `flush()` hands the counts over (and starts afresh)."""

    def __init__(self, sample: int = SAMPLE) -> None:
        self.sample = sample
        self.logged = 0
        self.counts: Counter[str] = Counter()
        self.total: Counter[str] = Counter()

    def keep(self, kind: str) -> bool:
        self.total[kind] += 1
        if self.logged < self.sample:
            self.logged += 1
            return True
        self.counts[kind] += 1
        return False

    def flush(self) -> dict[str, int]:
        counts = dict(self.counts)
        self.counts.clear()
        return counts


def _quietly(callback: Callable[..., None], *args: Any) -> None:
    try:
        callback(*args)
    except Exception:  # a listener's bug must not take the link down
        pass
