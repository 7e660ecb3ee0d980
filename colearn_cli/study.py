"""Runs one participant's sets and episodes with a World, an Agent, a Store and a Clock.

The live study and the simulated study are this same loop; only the clock, the world and
the human differ. Listeners (the console, the game, a progress bar) receive events through
`emit(kind, payload)`.
"""

from __future__ import annotations

import threading
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any

from colearn_cli.core.agent import QLearner
from colearn_cli.core.clock import Clock, SetClock
from colearn_cli.core.episode import ABORTED, run_episode
from colearn_cli.core.protocol import Protocol
from colearn_cli.core.signals import DetectRules
from colearn_cli.core.world import World
from colearn_cli.store import EpisodeRow, Store

Emit = Callable[[str, dict[str, Any]], None]

PER_EPISODE = "episode"  # live studies: a crash loses at most the episode in progress
PER_SET = "set"  # simulated studies: the seed re-creates a lost set


class WorldClock(Clock):
    """A simulated world's time as the study's clock; wall times derive from a fixed origin so
    a seeded simulated study writes identical rows."""

    def __init__(self, world: World, wall_origin: float = 1_700_000_000.0) -> None:
        self.world = world
        self.wall_origin = wall_origin

    def now(self) -> float:
        return self.world.now()

    def sleep_until(self, deadline: float) -> None:  # simulated time only moves with the world
        return None

    def wall(self) -> float:
        return self.wall_origin + self.world.now()


@dataclass
class StudyControl:
    """What the console can ask of a running study, from another thread."""

    abort_cause: str | None = None
    #: the last abort the study took from here (the experimenter's, the console's): an aborted
    #: episode with another cause was ended by its world (a WorldError)
    last_taken: str | None = None
    stop_after_episode: bool = False
    running: threading.Event = field(default_factory=lambda: _set_event())
    #: held by the controlling side whenever it changes `running` or `stop_after_episode`
    lock: threading.RLock = field(default_factory=threading.RLock)
    #: called under `lock` as an episode is admitted (a live run marks it as in progress)
    on_admit: Callable[[], None] | None = None

    def admit(self) -> bool:
        """Wait until the study may run, then admit the next episode: under `lock`, running is
        still set (a pause that came between the wake-up and here sends it back to waiting)
        and `on_admit` marks the episode begun, so no pause, stop or quit can fall in between
        and be told that no episode runs. False: the study is to stop instead."""
        while True:
            if not self.running.is_set():  # (wait() takes the event's own lock even when set)
                self.running.wait()
            with self.lock:
                if self.stop_after_episode:
                    return False
                if self.running.is_set():
                    if self.on_admit is not None:
                        self.on_admit()
                    return True

    def abort(self, cause: str = "operator") -> None:
        self.abort_cause = cause

    def take_abort(self) -> str | None:
        cause, self.abort_cause = self.abort_cause, None
        if cause is not None:
            self.last_taken = cause
        return cause


def _set_event() -> threading.Event:
    e = threading.Event()
    e.set()
    return e


@dataclass
class SetSummary:
    set_index: int
    episodes: int
    successes: int
    elapsed_s: float


class Study:
    """One participant's run through the protocol's sets."""

    def __init__(
        self,
        *,
        protocol: Protocol,
        participant_id: str,
        world: World,
        agent: QLearner,
        store: Store,
        clock: Clock,
        session_id: int | None = None,
        commit: str = PER_EPISODE,
        emit: Emit | None = None,
        control: StudyControl | None = None,
        between_sets: Callable[[int], None] | None = None,
    ) -> None:
        self.protocol = protocol
        self.pid = participant_id
        self.world = world
        self.agent = agent
        self.store = store
        self.clock = clock
        self.session_id = session_id
        self.commit = commit
        self.emit = emit
        self.control = control or StudyControl()
        self.between_sets = between_sets
        self.rules = DetectRules.from_protocol(protocol)
        self.episode_no = store.last_episode(participant_id)
        self.set_index = 1
        self.set_clock: SetClock | None = None

    # -- resume ---------------------------------------------------------------------------
    def restore(self, world_state: bool = True) -> tuple[int, float]:
        """Load the last checkpoint; returns (set to continue, set time already used).
        world_state=False: the agent only (a fresh world and human go on from the checkpoint)."""
        cp = self.store.checkpoint(self.pid)
        if cp is None:
            return 1, 0.0
        self.agent.load_state_dict(cp["agent"])
        if world_state:
            self.world.load_state_dict(cp["world"])
        self.episode_no = self.store.last_episode(self.pid)
        set_index, elapsed = int(cp["set_index"]), float(cp["set_elapsed_s"])
        if elapsed >= self.protocol.set_seconds - 1e-9:
            return set_index + 1, 0.0
        return set_index, elapsed

    def _checkpoint(self, set_index: int, elapsed: float) -> None:
        self.store.save_checkpoint(
            self.pid,
            episode=self.episode_no,
            set_index=set_index,
            set_elapsed_s=elapsed,
            agent_state=self.agent.state_dict(),
            world_state=self.world.state_dict(),
        )

    # -- running --------------------------------------------------------------------------
    def run(
        self, start_set: int = 1, elapsed_s: float = 0.0, last_set: int | None = None
    ) -> list[SetSummary]:
        last = last_set or self.protocol.sets
        out = []
        for set_index in range(start_set, last + 1):
            out.append(self.run_set(set_index, elapsed_s))
            elapsed_s = 0.0
            if self.control.stop_after_episode:
                break
            if self.between_sets is not None:
                self.between_sets(set_index)
        if (
            out
            and out[-1].set_index == self.protocol.sets
            and out[-1].elapsed_s >= self.protocol.set_seconds - 1e-9
        ):
            self.store.set_status(self.pid, "finished")
        return out

    def run_set(self, set_index: int, elapsed_s: float = 0.0) -> SetSummary:
        p = self.protocol
        self.set_index = set_index
        clock = SetClock(p.set_seconds, self.clock.now, elapsed_s)
        self.set_clock = clock
        store = self.store
        store.upsert_set(
            self.pid,
            set_index,
            session_id=self.session_id,
            status="running",
            set_seconds=p.set_seconds,
            elapsed_s=elapsed_s,
            episodes=self._episodes_in_set(set_index),
            started_wall=self.clock.wall(),
        )
        if self.emit:
            self.emit("set_start", {"set": set_index, "left": clock.left()})
        pending: list[EpisodeRow] = []
        n = successes = 0
        take_abort = self.control.take_abort  # polled at every instant of every episode
        while not clock.expired():
            if not self.control.admit():
                break
            self.episode_no += 1
            set_start = clock.elapsed()
            wall0, mono0 = self.clock.wall(), self.clock.now()
            if self.emit:
                self.emit("episode_begin", {"episode": self.episode_no, "set": set_index})
            res = run_episode(self.world, self.agent, p, self.rules, self.emit, take_abort)
            row = EpisodeRow(
                self.pid,
                self.episode_no,
                set_index,
                self.session_id,
                res,
                self.agent.q.tolist(),
                set_start,
                wall0,
                self.clock.wall(),
                mono0,
                self.clock.now(),
            )
            pending.append(row)
            n += 1
            successes += res.success
            if self.commit == PER_EPISODE:
                self._commit(pending, set_index, clock, running=True)
                pending = []
            if self.emit:
                self.emit(
                    "committed" if self.commit == PER_EPISODE else "episode_done",
                    {
                        "episode": self.episode_no,
                        "result": res,
                        "set": set_index,
                        "left": clock.left(),
                    },
                )
            if res.outcome == ABORTED and self.control.stop_after_episode:
                break
        finished = clock.expired()
        self._commit(pending, set_index, clock, running=not finished)
        if self.emit:
            # the whole set's counts (a resumed set holds the episodes of the run before too)
            episodes, set_successes = self._set_counts(set_index)
            self.emit(
                "set_end", {"set": set_index, "episodes": episodes, "successes": set_successes}
            )
        return SetSummary(set_index, n, successes, clock.elapsed())

    def _set_counts(self, set_index: int) -> tuple[int, int]:
        """(episodes, successes) stored for the set, over every session that ran it."""
        row = self.store.conn.execute(
            "SELECT COUNT(*), COALESCE(SUM(outcome = 'success'), 0) FROM episodes"
            " WHERE participant_id = ? AND set_index = ?",
            (self.pid, set_index),
        ).fetchone()
        return int(row[0]), int(row[1])

    def _episodes_in_set(self, set_index: int) -> int:
        row = self.store.conn.execute(
            "SELECT COUNT(*) FROM episodes WHERE participant_id = ? AND set_index = ?",
            (self.pid, set_index),
        ).fetchone()
        return int(row[0])

    def _commit(
        self, rows: list[EpisodeRow], set_index: int, clock: SetClock, running: bool
    ) -> None:
        """The episodes, the set's progress and the agent state in one transaction."""
        elapsed = min(clock.elapsed(), self.protocol.set_seconds)
        with self.store.atomic():
            if rows:
                self.store.write_episodes(rows)
            self.store.upsert_set(
                self.pid,
                set_index,
                session_id=self.session_id,
                status="running" if running else "finished",
                set_seconds=self.protocol.set_seconds,
                elapsed_s=elapsed if running else self.protocol.set_seconds,
                episodes=self._episodes_in_set(set_index),
                ended_wall=None if running else self.clock.wall(),
            )
            self._checkpoint(set_index, elapsed if running else self.protocol.set_seconds)
