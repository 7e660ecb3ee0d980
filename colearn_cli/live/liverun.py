"""`LiveRun`: one live participant's sets, their state machine and the experimenter's controls.

`LiveRun.run()` runs the sets in the calling thread (the console's worker thread, or the main
thread headless); the experimenter's actions (start/pause/resume, abort, emergency stop, notes,
overrides, quit) are methods that any thread may call and that never wait for the study loop.
Its parts: the state table (states.py), the stops (safety.py), the game (game_coupling.py),
the records (records.py) and the crash bookkeeping (recovery.py).
"""

from __future__ import annotations

import threading
import time
from collections.abc import Callable
from typing import Any

from colearn_cli.core.agent import QLearner
from colearn_cli.core.clock import Clock
from colearn_cli.core.protocol import Protocol
from colearn_cli.core.world import World
from colearn_cli.live import recovery
from colearn_cli.live import states as st
from colearn_cli.live.blocks import BlockWalk
from colearn_cli.live.events import StudyEvents
from colearn_cli.live.game_coupling import GameCoupling
from colearn_cli.live.lock import ParticipantLock
from colearn_cli.live.options import KEYBOARD, RunOptions
from colearn_cli.live.records import RunRecords
from colearn_cli.live.safety import RunSafety
from colearn_cli.store import Store
from colearn_cli.study import PER_EPISODE, Study, StudyControl
from colearn_cli.wiring import colearn_version, command_line

Listener = Callable[[str, dict[str, Any]], None]
AfterSet = Callable[[int, bool], None]


class LiveRun:
    """A live study for one participant: the Study, its world, the experimenter's controls."""

    def __init__(
        self,
        opts: RunOptions,
        *,
        store: Store,
        ops: Store,
        lock: ParticipantLock,
        protocol: Protocol,
        world: World,
        human: Any,
        agent: QLearner,
        clock: Clock,
        listener: Listener | None = None,
        settings: dict[str, Any] | None = None,
    ) -> None:
        self.opts, self.pid = opts, opts.participant
        self.store, self.ops = store, ops  # ops: the console's writes, on their own connection
        self._file_lock = lock
        self.protocol, self.world, self.human, self.agent, self.clock = (
            protocol,
            world,
            human,
            agent,
            clock,
        )
        self.listener = listener
        self.after_set: AfterSet | None = None
        self.control = StudyControl()
        self.control.running.clear()
        self.mutex = threading.RLock()
        self.machine = st.RunState(st.WAITING)
        self.in_episode = False
        self.episode: int | None = None
        self.stage: str | None = None  # button | running | done
        self.between_done = threading.Event()
        self.closed = False
        self._thread: threading.Thread | None = None
        self._done = threading.Event()  # run() has returned
        self.started_mono: float | None = None  # time.monotonic() of the last start / resume
        self.refusal: str | None = None  # why the last start() was refused, for the console
        self.events = StudyEvents(self)
        self.controls = st.RunControls(self)
        self.study = Study(
            protocol=protocol,
            participant_id=self.pid,
            world=world,
            agent=agent,
            store=store,
            clock=clock,
            session_id=None,
            commit=PER_EPISODE,
            emit=self.events.on_event,
            control=self.control,
            between_sets=self.events.between_sets,
        )
        # may refuse: before the session row
        self.start_set, self.start_elapsed, self.recovered = recovery.start_point(
            store, self.study, protocol, agent, opts
        )
        self.blocks = BlockWalk(self)  # a study participant's blocks (none otherwise)
        self.session_id = store.begin_session(
            self.pid,
            world=opts.world,
            human=(opts.human or (KEYBOARD if opts.world != "ros" else None)),
            command=command_line(),
            wall=clock.wall(),
            mono=clock.now(),
            resumed=opts.resume,
            version=colearn_version(),
            settings=settings,
        )
        self.study.session_id = self.session_id
        self.records = RunRecords(self)
        self.safety = RunSafety(self)
        self.game = GameCoupling(self)
        self.game_link = self.game.link

    @property
    def state(self) -> str:
        """What the run is doing (states.py), as the console shows it."""
        return self.machine.state

    def finished(self) -> bool:
        """Whether the participant has finished every set (as stored)."""
        row = self.store.participant(self.pid)
        return row is not None and row["status"] == "finished"

    # -- running (the study thread) ----------------------------------------------------------
    def run(self) -> None:
        """Run the sets from the start point to the end (or until quit); in the calling thread."""
        self._thread = threading.current_thread()
        try:
            if self.start_set > self.protocol.sets:
                # killed after the last set, before its questionnaire or interview
                self.events.between_sets(self.protocol.sets)
                if self.state != st.QUITTING:
                    self.store.set_status(self.pid, "finished")
            else:
                if (
                    self.start_set > 1
                    and self.start_elapsed == 0
                    and self.questionnaire_due(self.start_set - 1)
                ):
                    # the questionnaire a kill interrupted
                    self.events.between_sets(self.start_set - 1)
                if self.opts.autostart:
                    self.game.wait_connected()
                    self.start()
                self._run_sets()
        finally:
            with self.mutex:
                finished = self.finished()
                self.records.close_pause()
                if finished:
                    self.machine.fire("finish")
            self._done.set()
            self.forward("run_end", {"finished": finished})

    def _run_sets(self) -> None:
        """From the start set to the last, skipping sets already finished (a `--set N` run
        may have done a later set first); finished only when every set is."""
        n = self.protocol.sets
        done = {s["set_index"] for s in self.store.sets(self.pid) if s["status"] == "finished"}
        for set_index in range(self.start_set, n + 1):
            if set_index in done and set_index != self.start_set:
                continue
            elapsed = self.start_elapsed if set_index == self.start_set else 0.0
            self.blocks.enter(set_index)
            self.study.run(set_index, elapsed, last_set=set_index)
            if self.control.stop_after_episode:
                break
        done = {s["set_index"] for s in self.store.sets(self.pid) if s["status"] == "finished"}
        all_done = done >= set(range(1, n + 1))
        if all_done != self.finished():
            self.store.set_status(self.pid, "finished" if all_done else "running")

    def forward(self, kind: str, payload: dict[str, Any]) -> None:
        """An event to the listener (the console, or the headless printer)."""
        if self.listener is not None:
            payload.setdefault("mono", time.monotonic())
            payload.setdefault("state", self.state)
            self.listener(kind, payload)

    # the experimenter's commands (states.py), the safety side and the records, as the
    # console calls them
    def start(self) -> bool:
        """Start a waiting set, resume a paused one, or cancel a pending pause."""
        return self.controls.start()

    def pause(self) -> bool:
        """Pause after the episode in progress (at once if none is)."""
        return self.controls.pause()

    def toggle(self) -> bool:
        """The space bar: start / pause / resume."""
        return self.controls.toggle()

    def abort_episode(self, cause: str = "operator") -> bool:
        """Abort the episode in progress: kept as aborted, not learned from."""
        return self.controls.abort_episode(cause)

    def can_quit(self) -> bool:
        return self.controls.can_quit()

    def quit(self) -> bool:
        """End the run between episodes or after a stop; the participant can --resume later."""
        return self.controls.quit()

    def shutdown(self, cause: str = "console closed") -> None:
        """Let the study thread end now: the episode in progress is aborted and stored."""
        self.controls.shutdown(cause)

    def emergency_stop(self) -> None:
        self.safety.emergency_stop()

    def mark_object(self, outcome: str) -> bool:
        return self.safety.mark_object(outcome)

    def robot_state(self) -> dict[str, Any] | None:
        return self.safety.robot_state()

    def pending_watchdog(self) -> str | None:
        return self.safety.pending_watchdog()

    @property
    def watchdog_cause(self) -> str | None:
        """The watchdog's cause while the set waits for the experimenter (a real robot's stop)."""
        return self.safety.watchdog_cause

    def add_note(self, text: str, wall: float | None = None, mono: float | None = None) -> None:
        self.records.add_note(text, wall, mono)

    def last_failure(self) -> dict[str, Any] | None:
        return self.records.last_failure()

    def override_liability(self, episode: int, override: str, reason: str | None = None) -> None:
        self.records.override_liability(episode, override, reason)

    def questionnaire_due(self, set_index: int) -> bool:
        return self.blocks.asks_questionnaire(set_index) and self.records.questionnaire_due(
            set_index
        )

    def interview_due(self) -> bool:
        return self.records.interview_due()

    def save_questionnaire(self, set_index: int, answers: tuple[int, ...]) -> Any:
        return self.records.save_questionnaire(set_index, answers)

    # -- what the console reads (any thread) -------------------------------------------------
    def set_left(self) -> float | None:
        sc = self.study.set_clock
        if sc is None:  # before the first set starts; nothing left once every set is done
            done = self.start_set > self.protocol.sets
            return 0.0 if done else self.protocol.set_seconds - self.start_elapsed
        return sc.left()

    def episode_clock(self) -> tuple[float, float]:
        """(seconds used, episode length) of the episode clock; 0 before the button is released."""
        return self.events.episode_clock()

    # -- the end --------------------------------------------------------------------------
    def close(self) -> None:
        if self.closed:
            return
        thread = self._thread
        if (
            thread is not None
            and thread is not threading.current_thread()
            and not self._done.is_set()
        ):
            # (a worker thread may belong to a pool and outlive the run: wait for the run, not the thread)
            self.shutdown("the run closed")
            self._done.wait(timeout=30)
        self.closed = True
        try:
            # a stop after the last commit
            self.safety.audit_stops(self.store, self.episode, self.study.set_index)
            self.store.end_session(self.session_id, self.clock.wall())
        finally:
            try:
                self.world.close()
                self.game.close()
            finally:
                self.ops.close()
                self.store.close()
                self._file_lock.release()
