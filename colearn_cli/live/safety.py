"""The safety side of a live run: the emergency stop, the watchdog's stops and their
acknowledgement, and the experimenter's judgement of the object on the real robot.

After any stop nothing moves until the experimenter says so: a watchdog stop pauses the set
and the world moves the arm again only after `acknowledge_watchdog` (space, in the console);
an emergency stop aborts the episode and stops the set.
"""

from __future__ import annotations

import time
from typing import TYPE_CHECKING, Any, Final

from colearn_cli.live import states as st
from colearn_cli.store import Store

if TYPE_CHECKING:
    from colearn_cli.live.liverun import LiveRun

#: how an episode the real robot's watchdog cut off ends (core/episode.py: "aborted: " + WorldError cause)
WATCHDOG_CAUSE: Final = "aborted: watchdog:"


class RunSafety:
    """The stops of one LiveRun (which holds the state, the lock and the world)."""

    def __init__(self, run: LiveRun) -> None:
        self.run = run
        #: the watchdog's cause while the set waits for the experimenter (a real robot's stop)
        self.watchdog_cause: str | None = None
        self._stops_written = 0  # how many of the world's stop_log entries are in the audit log
        world = run.world
        if hasattr(world, "wait_for_acknowledge"):
            # a stop between episodes must not leave the next reset waiting unseen inside the
            # world: it raises there, the episode is aborted, and the set pauses (below)
            world.wait_for_acknowledge = False  # type: ignore[attr-defined]

    def emergency_stop(self) -> None:
        """Robot to a safe stop now, the episode aborted, the set paused."""
        run = self.run
        simulated = run.opts.world != "ros"
        with run.mutex:
            run.control.running.clear()
            if run.in_episode:
                run.control.abort("emergency stop")
                run.machine.fire("emergency_stop_in_episode")
            elif run.machine.can("emergency_stop"):
                if run.records.pause_id is None and run.state != st.WAITING:
                    run.records.open_pause("emergency_stop")
                run.machine.fire("emergency_stop")
            self.interrupt()
        if not simulated:
            run.world.stop()  # a real robot stops from here; a simulated one in its study thread
        run.ops.audit(
            run.pid, "emergency_stop", {"episode": run.episode, "set": run.study.set_index}
        )
        run.forward("state", {})

    def interrupt(self) -> None:
        """Wake the world from whatever it waits for (an abort or a stop is pending)."""
        interrupt = getattr(self.run.world, "interrupt", None)
        if interrupt is not None:
            interrupt.set()

    def watchdog_stopped(self, cause: str, set_clock: Any) -> None:
        """The watchdog stopped the real robot and the episode was aborted (under the run's
        lock): no more episodes until the experimenter resumes (start() acknowledges the stop
        to the world); the set clock pauses. Headless, nobody can resume: the run ends after
        this episode and `--resume` continues (a new world, the experimenter's decision)."""
        run = self.run
        self.watchdog_cause = cause
        run.control.running.clear()
        if run.state == st.STOPPING:
            return  # the emergency stop came first: it pauses the set as emergency_stop
        run.records.pending_pause = None
        if set_clock is not None and set_clock.left() > 0:
            run.records.open_pause("watchdog")
        run.machine.fire("watchdog_stop")
        if run.opts.autostart:
            run.control.stop_after_episode = True
            run.control.running.set()

    def acknowledge_watchdog(self) -> None:
        """The experimenter resumes after a watchdog stop (the console showed it): the world may
        move the arm again at the next reset. Motion never restarts without this."""
        run = self.run
        pending = getattr(run.world, "awaiting_experimenter", None)
        cause = pending or self.watchdog_cause
        if cause is None:
            return
        acknowledge = getattr(run.world, "acknowledge", None)
        if callable(acknowledge):
            acknowledge()
        self.watchdog_cause = None
        run.ops.audit(
            run.pid,
            "watchdog_acknowledged",
            {"cause": cause, "set": run.study.set_index, "episode": run.episode},
        )

    def pending_watchdog(self) -> str | None:
        """The watchdog's cause while the robot is stopped and not yet acknowledged."""
        return getattr(self.run.world, "awaiting_experimenter", None) or self.watchdog_cause

    def audit_stops(self, store: Store, episode: int | None, set_index: int | None) -> None:
        """The world's watchdog stops not yet recorded, into the audit log (with the episode
        that was stored when they were written, and their monotonic and wall times)."""
        log = getattr(self.run.world, "stop_log", None)
        if not log:
            return
        new = list(log[self._stops_written :])
        now_mono, now_wall = time.monotonic(), time.time()
        for trip in new:
            delay = trip.stop_delay_s
            store.audit(
                self.run.pid,
                "watchdog_stop",
                {
                    "episode": episode,
                    "set": set_index,
                    "cause": trip.cause,
                    "stream": trip.stream,
                    "detected_mono": trip.detected_at,
                    "last_fresh_mono": trip.last_fresh_at,
                    "stop_commanded_mono": trip.stop_commanded_at,
                    "stop_delay_ms": None if delay is None else round(delay * 1000, 3),
                    "detected_wall": now_wall - (now_mono - trip.detected_at),
                },
            )
        self._stops_written += len(new)

    def mark_object(self, outcome: str) -> bool:
        """The experimenter's judgement of the object on the real robot (success: the person
        holds it; drop): overrides the world's inference for the episode in progress."""
        run = self.run
        mark = getattr(run.world, "operator_mark", None)
        with run.mutex:
            ok = callable(mark) and run.in_episode and run.stage == "running"
            episode = run.episode
        if not ok or mark is None:
            return False
        mark(outcome)
        run.ops.audit(run.pid, "operator_mark", {"episode": episode, "mark": outcome})
        return True

    def robot_state(self) -> dict[str, Any] | None:
        """The real robot's state for the console (RosWorld.robot_state), else None."""
        try:
            state = getattr(self.run.world, "robot_state", None)
        except Exception:
            return None
        return dict(state) if isinstance(state, dict) else None
