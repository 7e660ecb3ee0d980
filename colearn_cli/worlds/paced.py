"""A simulated world shown in (scaled) real time, so that a person can watch or play the human.

Simulated worlds jump from event to event (events) or step as fast as they can (pybullet);
`PacedWorld` holds every instant back until the study's clock reaches it, so world time t of an
episode happens at clock time t + offset (the offset is taken at each reset, so a pause between
episodes does not make the next one rush). Waiting is deadline based on the clock and can be cut
short by `interrupt` (an abort or an emergency stop), after which the wrapped `until` sees the
abort at once.
"""

from __future__ import annotations

import threading

from colearn_cli.core.clock import Clock
from colearn_cli.core.signals import Signals
from colearn_cli.core.world import Until, World, WorldWrapper

#: longest single wait, s of real time: the abort poll rate while nothing happens
MAX_WAIT_S = 0.02


class PacedWorld(WorldWrapper):
    """Wraps a simulated World; the same signals, at the clock's pace."""

    def __init__(self, inner: World, clock: Clock, speed: float = 1.0) -> None:
        if speed <= 0:
            raise ValueError("speed must be > 0")
        super().__init__(inner)
        self.clock = clock
        self.speed = speed
        self.interrupt = threading.Event()
        self._offset = 0.0
        self._owner: int | None = None  # the study thread (the one that resets)

    def reset(self) -> Signals:
        self._owner = threading.get_ident()
        self.interrupt.clear()
        sig = self.inner.reset()
        self._offset = self.clock.now() - sig.t
        return sig

    def _hold_until(self, t: float) -> None:
        deadline = t + self._offset
        while not self.interrupt.is_set():
            left = (deadline - self.clock.now()) / self.speed
            if left <= 0:
                return
            self.interrupt.wait(min(left, MAX_WAIT_S))

    def advance(self, until: Until, timeout: float) -> Signals:
        def paced(sig: Signals) -> bool:
            self._hold_until(sig.t)
            return until(sig)

        return self.inner.advance(paced, timeout)

    def stop(self) -> None:
        """From the study thread: stop the inner world. From any other thread: only cut the
        current wait short (a simulated world is not thread safe; the episode's abort path
        stops it in its own thread a moment later)."""
        self.interrupt.set()
        if self._owner is None or threading.get_ident() == self._owner:
            self.inner.stop()
