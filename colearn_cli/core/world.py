"""The World seam: what executes the robot's actions and reports physical signals (abstract)."""

from __future__ import annotations

from abc import ABC, abstractmethod
from collections.abc import Callable
from typing import Any

from colearn_cli.core.protocol import Protocol
from colearn_cli.core.signals import Signals

#: a stop condition for advance(): True ends the advance at that instant
Until = Callable[[Signals], bool]


class WorldError(RuntimeError):
    """The world cannot go on (a lost connection, a watchdog stop); the episode is aborted."""

    def __init__(self, cause: str) -> None:
        super().__init__(cause)
        self.cause = cause


class World(ABC):
    """One handover setup: a robot with the object, a human hand, the secondary task.

    The episode state machine (core/episode.py) drives it through this interface only, so
    the event-level, the PyBullet and the real robot are judged by the same code and the same
    `detect()`. Simulated worlds own their simulated human and advance simulated time; the
    real world senses the real person and advances with the wall clock.
    """

    #: a short identifier: "events", "pybullet", "ros"
    name: str = "world"

    @abstractmethod
    def reset(self) -> Signals:
        """Put the robot home holding the object (closure 1), the human hand out of the
        workspace, and the secondary task in its button stage. Returns the signals then."""

    @abstractmethod
    def start(self, action: str) -> None:
        """Begin executing one of the robot's actions (a predetermined motion). `wait`
        starts nothing; it only lets time pass. Returns at once."""

    @abstractmethod
    def advance(self, until: Until, timeout: float) -> Signals:
        """Let time pass until `until(signals)` is true or `timeout` seconds have passed,
        whichever is first, and return the signals at that instant. Simulated worlds check
        `until` at every event or physics step; a real one at its sensor rate.

        Quiet instants: if `until` has a `quiet(t)` method, a world may call `quiet(t)` in
        place of `until(signals)` at an instant whose signals differ from the last ones `until`
        was shown only in their time `t`; it answers as `until` would for them (docs/worlds.md,
        the event world does this)."""

    @abstractmethod
    def signals(self) -> Signals:
        """The signals now, without advancing."""

    @abstractmethod
    def now(self) -> float:
        """The world's time in seconds (simulated, or monotonic for a real robot)."""

    def end_episode(self, score: float) -> None:
        """The episode is over with this shared score (a simulated human learns from it)."""

    def stop(self) -> None:
        """Bring the robot to a safe stop / hold at once (emergency stop, watchdog)."""

    def close(self) -> None:
        """Release the world's resources (a physics server, a bridge connection)."""

    def use_protocol(self, protocol: Protocol) -> None:
        """From the next episode on, behave as `protocol` says (a study's next block: another
        condition's motion_speed, partial_closure, ...). Called between episodes only."""

    # Resume support: a simulated world's random streams (and its human) as plain data.
    def state_dict(self) -> dict[str, Any]:
        return {}

    def load_state_dict(self, state: dict[str, Any]) -> None:
        return None


class WorldWrapper(World):
    """A world around another one (pacing, a game view, ...): everything is passed to `inner`
    unless overridden; attributes the seam does not name (human, interrupt, ...) too."""

    def __init__(self, inner: World) -> None:
        self.inner = inner
        self.name = inner.name

    def __getattr__(self, name: str) -> object:
        inner = self.__dict__.get("inner")
        if inner is None:
            raise AttributeError(name)
        return getattr(inner, name)

    def reset(self) -> Signals:
        return self.inner.reset()

    def start(self, action: str) -> None:
        self.inner.start(action)

    def advance(self, until: Until, timeout: float) -> Signals:
        return self.inner.advance(until, timeout)

    def signals(self) -> Signals:
        return self.inner.signals()

    def now(self) -> float:
        return self.inner.now()

    def end_episode(self, score: float) -> None:
        self.inner.end_episode(score)

    def stop(self) -> None:
        self.inner.stop()

    def close(self) -> None:
        self.inner.close()

    def use_protocol(self, protocol: Protocol) -> None:
        self.inner.use_protocol(protocol)

    def state_dict(self) -> dict[str, Any]:
        return self.inner.state_dict()

    def load_state_dict(self, state: dict[str, Any]) -> None:
        self.inner.load_state_dict(state)
