"""What a live run does at each event of its Study: the run's state, the episode clock, the
mark of the episode in progress, the stops and pauses that wait for an episode to be stored,
and the questionnaire between sets."""

from __future__ import annotations

from typing import TYPE_CHECKING, Any

from colearn_cli.core.episode import ABORTED, EpisodeResult
from colearn_cli.live import recovery
from colearn_cli.live import states as st
from colearn_cli.live.game_coupling import is_game_abort
from colearn_cli.live.records import episode_row

if TYPE_CHECKING:
    from colearn_cli.live.liverun import LiveRun


class StudyEvents:
    """The Study's `emit` and `between_sets` for one LiveRun."""

    def __init__(self, run: LiveRun) -> None:
        self.run = run
        self._ep_clock0: float | None = None
        self._ep_length = run.protocol.episode_seconds
        self._ep_frozen: float | None = None
        # the study admits each episode under the run's lock and marks it in progress there:
        # a pause (stop, quit) between a start and the episode's begin waits for that episode
        run.control.lock = run.mutex
        run.control.on_admit = self.admitted

    def admitted(self) -> None:
        """(Under the lock, in the study thread.) The next episode is on its way."""
        self.run.in_episode = True
        self.run.control.last_taken = None

    def on_event(self, kind: str, payload: dict[str, Any]) -> None:
        """One event of the Study (its `emit`): the run's state, the mark, the listener."""
        run = self.run
        extra: dict[str, Any] = {}
        if kind == "set_start":
            with run.mutex:
                # the set clock runs only once the experimenter starts the set
                if not run.control.running.is_set():
                    sc = run.study.set_clock
                    assert sc is not None  # the Study makes the set's clock before set_start
                    sc.pause()
                    assert sc.paused_at is not None
                    # the Study made the clock before writing the set row; that write is not set time
                    elapsed0 = run.start_elapsed if payload["set"] == run.start_set else 0.0
                    sc.deadline = sc.paused_at + sc.length_s - elapsed0
                    run.machine.fire("set_ready")
                else:
                    run.machine.fire("set_autostarted")
        elif kind == "episode_begin":
            with run.mutex:
                run.in_episode = True
                run.episode = payload["episode"]
                run.stage = "button"
                self._ep_clock0 = None
                self._ep_frozen = None
            self.mark("button")
        elif kind == "episode_start":
            with run.mutex:
                run.stage = "running"
                self._ep_clock0 = run.clock.now()
                self._ep_length = payload["deadline"] - payload["t0"]
            self.mark("running")
        elif kind in ("decision", "step"):
            extra["q"] = run.agent.q.copy()
        elif kind == "episode_end":
            res: EpisodeResult = payload["result"]
            with run.mutex:
                run.stage = "done"
                self._ep_frozen = res.duration_s
        elif kind == "committed":
            # the watchdog's stops go on record first, before anyone is told of the episode
            run.safety.audit_stops(run.store, payload["episode"], payload["set"])
            extra["q"] = run.agent.q.copy()
            extra["row"] = episode_row(payload["episode"], payload["set"], payload["result"])
            with run.mutex:
                run.in_episode = False
                self.episode_stored(payload["result"])
        elif kind == "set_end":
            with run.mutex:
                run.records.close_pause()
                run.machine.fire("set_end")
        run.game.tell(kind, payload)
        run.forward(kind, {**payload, **extra})
        if kind == "committed":
            # after the console has it: a kill before this line leaves a mark of a stored
            # episode, which the resume recognises and drops
            recovery.clear_mark(run.store, run.pid)
            run.game.store_events()

    def episode_stored(self, res: EpisodeResult) -> None:
        """(Under the lock.) A pause, stop or watchdog stop that waited for the episode."""
        run = self.run
        set_clock = run.study.set_clock
        if res.outcome == ABORTED:
            run.game.episode_stored_aborted(res.end_cause, set_clock)
            cause = res.end_cause.removeprefix("aborted: ")
            if run.state != st.QUITTING and self.world_failed(cause):
                # the world cannot go on (a watchdog stop, a topic rosbridge refused, streams
                # that never came): the run stops in plain sight until the experimenter
                # resumes, instead of aborting every next episode at its reset
                run.safety.watchdog_stopped(cause, set_clock)
        if (
            run.state in (st.PAUSING, st.STOPPING)
            and set_clock is not None
            and set_clock.left() > 0
        ):
            if run.state == st.PAUSING:
                reason = run.records.pending_pause or "operator"
            else:
                reason = "emergency_stop"
            run.records.pending_pause = None
            run.records.open_pause(reason)
            run.machine.fire(
                "paused_after_episode" if run.state == st.PAUSING else "stopped_after_episode"
            )

    def world_failed(self, cause: str) -> bool:
        """Whether an aborted episode was ended by its world (a WorldError), not by the
        experimenter, the console or the game's loss (which pauses the set on its own)."""
        return cause != self.run.control.last_taken and not is_game_abort(cause)

    def mark(self, stage: str) -> None:
        """The episode in progress, so that a kill leaves a trace (cleared once committed)."""
        run = self.run
        sc = run.study.set_clock
        recovery.write_mark(
            run.store,
            run.pid,
            episode=run.episode,
            set_index=run.study.set_index,
            session_id=run.session_id,
            stage=stage,
            set_clock_start_s=sc.elapsed() if sc is not None else 0.0,
            epsilon=run.agent.epsilon,
            wall=run.clock.wall(),
            mono=run.clock.now(),
        )

    def between_sets(self, set_index: int) -> None:
        """After each set: the questionnaire (and after the last, the interview), through
        `after_set`, which returns when they are done (or `between_done` is set)."""
        run = self.run
        last = set_index >= run.protocol.sets
        with run.mutex:
            if run.machine.fire("set_end") and not run.opts.autostart:
                run.control.running.clear()
            run.between_done.clear()
        run.forward("between_sets", {"set": set_index, "last": last})
        if run.after_set is not None and run.state != st.QUITTING:
            run.after_set(set_index, last)
        with run.mutex:
            if not last:
                run.machine.fire("between_sets_done")

    def episode_clock(self) -> tuple[float, float]:
        """(seconds used, episode length) of the episode clock; 0 before the button is released."""
        with self.run.mutex:
            if self._ep_frozen is not None:
                return min(self._ep_frozen, self._ep_length), self._ep_length
            if self._ep_clock0 is None:
                return 0.0, self._ep_length
            return min(self.run.clock.now() - self._ep_clock0, self._ep_length), self._ep_length
