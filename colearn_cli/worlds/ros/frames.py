"""Every frame the outcome inference needs, judged in the order it was measured.

The glove's pose, the hand's closure and the arm's position come as separate messages, each
measured at its own instant (its header stamp). A look at the world combines only the latest of
each, so between two looks two changes merge into one: the hand released (closure past the
holding threshold) and the glove gone from the object look simultaneous, and a person who had
the object in the partly open hand and left with it looks like nobody at the object when it was
let go (a drop). A busy machine makes the looks rarer and the merges likelier.

So the adapters queue every accepted frame here (`Frames.add`, on the receive thread, after the
watchdog took it), and each look judges the queued frames one by one in the order they were
measured (`Frames.take`), each against the latest of the other streams measured before it.

A frame's place in time is its header stamp mapped onto the world's clock: per stream, the
smallest receipt-minus-stamp offset seen over the last `OFFSET_WINDOW_S` (the least delayed
frame) is the offset between the sender's clock and the world's, so machines whose clocks
differ still interleave right, and a frame that waited in a busy receive path keeps its place.
A frame is never placed after its receipt. A stream without time stamps (NatNet frame numbers,
an unstamped pose, the grasp signal, a commanded closure) is placed at its receipt.

The queue is bounded (`MAX_FRAMES`): on a flood the oldest frames are not judged (counted in
`dropped`), but the latest dropped value of each stream still comes first out of `take`, unjudged,
so the view of a stream that a flood of another pushed out stays right.
"""

from __future__ import annotations

import math
import threading
from collections import deque
from typing import Any, Final

#: what a frame carries
GLOVE: Final = "glove"  # (position or None, normal or None, valid)
GRASP: Final = "grasp"  # the glove's grasp signal (bool or None)
CLOSURE: Final = "closure"  # the hand's closure (0 open .. 1 closed)
ARM: Final = "arm"  # the tool position (a numpy array)

#: frames waiting for a look; on a flood the oldest go unjudged (10 s of four streams at 100 Hz,
#: a look's worth of judging stays within some 40 ms)
MAX_FRAMES: Final = 4096
#: how far back a stream's clock offset is looked for (long enough to span a stall of the
#: receive path, short enough to follow a sender's clock that was set)
OFFSET_WINDOW_S: Final = 30.0


class StampClock:
    """One stream's header stamps mapped onto the world's clock (see the module's docstring).

    The offset is the minimum of receipt - stamp over the last `window_s` of receipts, kept as a
    monotonic deque (each receipt enters and leaves once)."""

    __slots__ = ("window_s", "_offsets")

    def __init__(self, window_s: float = OFFSET_WINDOW_S) -> None:
        self.window_s = window_s
        self._offsets: deque[tuple[float, float]] = deque()  # (receipt, offset), offsets rising

    def place(self, t: float, stamp: float | None) -> float:
        """Where on the world's clock a frame received at `t` with `stamp` was measured."""
        if stamp is None:
            return t
        off = t - stamp
        q = self._offsets
        while q and q[-1][1] >= off:
            q.pop()
        q.append((t, off))
        while q[0][0] < t - self.window_s:
            q.popleft()
        return stamp + q[0][1]  # this frame's own offset is in the window: never after t


class Frames:
    """The bounded queue of accepted frames, from the adapters to the outcome's judge."""

    def __init__(self, maxlen: int = MAX_FRAMES) -> None:
        self.maxlen = maxlen
        self._queue: deque[tuple[float, int, str, Any]] = deque(maxlen=maxlen)
        self._lock = threading.Lock()
        self._seq = 0
        self.dropped = 0  # frames a flood pushed out before a look judged them
        self._unjudged: dict[str, Any] = {}  # the latest pushed-out value of each stream
        self.clocks: dict[str, StampClock] = {}

    def add(self, kind: str, t: float, value: Any, stamp: float | None = None) -> None:
        """A frame received at `t` (the world's clock); `stamp` its sender's time in seconds
        (a header stamp), None when it has none."""
        with self._lock:
            clock = self.clocks.get(kind)
            if clock is None:
                clock = self.clocks[kind] = StampClock()
            at = clock.place(t, stamp)
            if len(self._queue) == self.maxlen:
                old = self._queue.popleft()
                self._unjudged[old[2]] = old[3]
                self.dropped += 1
            self._seq += 1
            self._queue.append((at, self._seq, kind, value))

    def take(self) -> list[tuple[float, int, str, Any]]:
        """Every queued frame as (when measured, arrival number, kind, value), in the order it
        was measured (arrival breaks ties), after the latest value of each stream a flood pushed
        out (measured at -inf: never judged); the queue is empty afterwards."""
        with self._lock:
            frames = list(self._queue)
            self._queue.clear()
            lost = [(-math.inf, 0, kind, value) for kind, value in self._unjudged.items()]
            self._unjudged.clear()
        frames.sort()
        return lost + frames

    def __len__(self) -> int:
        return len(self._queue)
