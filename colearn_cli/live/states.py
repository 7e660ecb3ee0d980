"""The live run's states and the one table of transitions between them.

Every change of `LiveRun.state` goes through `RunState.fire(event)`: an event moves the run
from one of the states listed for it to the event's target state; from any other state the
event changes nothing (and `fire` says so by returning False). The experimenter's commands
(start, pause, quit) are refused exactly when their event does not apply.
"""

from __future__ import annotations

import time
from collections.abc import Callable
from typing import TYPE_CHECKING, Final

if TYPE_CHECKING:
    from colearn_cli.live.liverun import LiveRun

# what the run is doing, as the console shows it
WAITING: Final = "waiting"  # a set is ready; space starts it (the set clock is not running)
RUNNING: Final = "running"
PAUSING: Final = "pausing"  # pause asked during an episode: it pauses when the episode is stored
PAUSED: Final = "paused"
STOPPING: Final = "stopping"  # emergency stop asked; the episode is being aborted
STOPPED: Final = "stopped"  # after an emergency stop: robot stopped, set paused
#: the real robot's watchdog stopped it: set paused until the experimenter resumes
WATCHDOG: Final = "watchdog"
BETWEEN: Final = "between_sets"  # questionnaire / interview
QUITTING: Final = "quitting"
FINISHED: Final = "finished"
STATES: Final = (
    WAITING,
    RUNNING,
    PAUSING,
    PAUSED,
    STOPPING,
    STOPPED,
    WATCHDOG,
    BETWEEN,
    QUITTING,
    FINISHED,
)
#: states in which no episode runs and the run may be quit
IDLE_STATES: Final = (WAITING, PAUSED, STOPPED, WATCHDOG, BETWEEN, FINISHED)

_ALL = frozenset(STATES)

#: event -> (the states it applies in, the state it leads to)
TRANSITIONS: Final[dict[str, tuple[frozenset[str], str]]] = {
    # a set begins: it waits for space, or runs at once (headless --autostart)
    "set_ready": (_ALL - {QUITTING, FINISHED}, WAITING),
    "set_autostarted": (_ALL - {QUITTING, FINISHED}, RUNNING),
    # the experimenter: space starts a waiting set or resumes after a pause or a stop ...
    "start": (frozenset({WAITING, PAUSED, STOPPED, WATCHDOG}), RUNNING),
    # ... or cancels a pause that waits for the episode to end
    "keep_going": (frozenset({PAUSING}), RUNNING),
    "pause_after_episode": (frozenset({RUNNING}), PAUSING),
    "pause_now": (frozenset({RUNNING}), PAUSED),
    # the participant's game went away (mid-episode, or its episode was stored aborted)
    "game_lost": (frozenset({RUNNING}), PAUSING),
    # the emergency stop: the episode in progress is aborted, or the set stops at once
    "emergency_stop_in_episode": (_ALL - {FINISHED, BETWEEN}, STOPPING),
    "emergency_stop": (_ALL - {BETWEEN, FINISHED, QUITTING}, STOPPED),
    # the real robot's watchdog cut an episode off (an emergency stop that came first stays)
    "watchdog_stop": (_ALL - {QUITTING, STOPPING, FINISHED}, WATCHDOG),
    # an episode was stored while a pause or a stop waited for it
    "paused_after_episode": (frozenset({PAUSING}), PAUSED),
    "stopped_after_episode": (frozenset({STOPPING}), STOPPED),
    # the set's time is up: the questionnaire (and after the last set, the interview)
    "set_end": (_ALL - {QUITTING, FINISHED}, BETWEEN),
    "between_sets_done": (frozenset({BETWEEN}), WAITING),
    # the experimenter quits between episodes; a closing console ends the run whatever it does
    "quit": (frozenset(IDLE_STATES), QUITTING),
    "shutdown": (_ALL - {FINISHED}, QUITTING),
    # every set is finished (the run's last word: only `quit` leaves it)
    "finish": (_ALL, FINISHED),
}

OnChange = Callable[[str, str, str], None]


class RunState:
    """The run's current state, changed only by the events of `TRANSITIONS`.

    Not thread safe by itself: the run holds its lock around `can`/`fire`.
    """

    def __init__(self, state: str = WAITING, on_change: OnChange | None = None) -> None:
        if state not in _ALL:
            raise ValueError(f"unknown run state {state!r}")
        self.state = state
        #: called as on_change(before, event, after) for every transition that happens
        self.on_change = on_change

    def can(self, event: str) -> bool:
        """Whether `event` applies in the current state."""
        return self.state in TRANSITIONS[event][0]

    def fire(self, event: str) -> bool:
        """Take the event's transition if it applies; returns whether it did."""
        sources, target = TRANSITIONS[event]
        if self.state not in sources:
            return False
        before, self.state = self.state, target
        if self.on_change is not None:
            self.on_change(before, event, target)
        return True


class RunControls:
    """The experimenter's commands, from any thread: each fires its event of the table under
    the run's lock and returns at once (False: refused in this state)."""

    def __init__(self, run: LiveRun) -> None:
        self.run = run

    def start(self) -> bool:
        """Start a waiting set, resume a paused one, or cancel a pending pause."""
        run = self.run
        with run.mutex:
            if run.machine.fire("keep_going"):
                run.control.running.set()
                return True
            if not run.machine.can("start"):
                return False
            refusal = run.game.refusal()
            if refusal is not None:
                run.refusal = refusal
                return False
            run.safety.acknowledge_watchdog()
            run.records.close_pause()
            if run.study.set_clock is not None:
                run.study.set_clock.resume()
            run.started_mono = time.monotonic()
            run.machine.fire("start")
            run.control.running.set()
        run.forward("state", {})
        return True

    def pause(self) -> bool:
        """Pause after the episode in progress (at once if none is)."""
        run = self.run
        with run.mutex:
            if not run.machine.can("pause_now"):
                return False
            run.control.running.clear()
            if run.in_episode:
                run.machine.fire("pause_after_episode")
            else:
                run.records.open_pause("operator")
                run.machine.fire("pause_now")
        run.forward("state", {})
        return True

    def toggle(self) -> bool:
        """The space bar: start / pause / resume."""
        run = self.run
        with run.mutex:
            state = run.state
        return self.pause() if state == RUNNING else self.start()

    def abort_episode(self, cause: str = "operator") -> bool:
        """Abort the episode in progress: kept as aborted, not learned from."""
        run = self.run
        with run.mutex:
            if not run.in_episode:
                return False
            run.control.abort(cause)
            run.safety.interrupt()
        return True

    def can_quit(self) -> bool:
        run = self.run
        with run.mutex:
            return run.machine.can("quit") and not run.in_episode

    def quit(self) -> bool:
        """End the run between episodes or after a stop; the participant can --resume later."""
        run = self.run
        with run.mutex:
            if not (run.machine.can("quit") and not run.in_episode):
                return False
            run.records.close_pause()
            run.machine.fire("quit")
            run.control.stop_after_episode = True
            run.control.running.set()
            run.between_done.set()
        return True

    def shutdown(self, cause: str = "console closed") -> None:
        """Let the study thread end now, whatever it is doing: the episode in progress is
        aborted (and stored as such), waits are released. For a console that is closing."""
        run = self.run
        with run.mutex:
            run.machine.fire("shutdown")
            run.control.stop_after_episode = True
            if run.in_episode:
                run.control.abort(cause)
            run.control.running.set()
            run.between_done.set()
            run.safety.interrupt()
