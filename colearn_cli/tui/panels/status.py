"""The console's top line: who is running, in which world, and the run's state in words."""

from __future__ import annotations

from rich.text import Text

from colearn_cli.live.runner import (
    BETWEEN,
    FINISHED,
    PAUSED,
    PAUSING,
    RUNNING,
    STOPPED,
    STOPPING,
    WAITING,
    WATCHDOG,
)
from colearn_cli.tui.panels.base import Panel

STATE_TEXT = {
    WAITING: ("press space to start the set", "yellow"),
    RUNNING: ("running", "green"),
    PAUSING: ("pausing after this episode (space: keep going)", "yellow"),
    PAUSED: ("paused (space resumes)", "yellow"),
    STOPPING: ("EMERGENCY STOP: aborting the episode", "bold white on red"),
    STOPPED: ("EMERGENCY STOP: robot stopped, set paused (space resumes)", "bold white on red"),
    WATCHDOG: (
        "WATCHDOG STOP: the robot is held, set paused; check the cause (space resumes)",
        "bold white on red",
    ),
    BETWEEN: ("questionnaire", "cyan"),
    "quitting": ("quitting", "yellow"),
    FINISHED: ("finished: every set is done (q quits)", "bold green"),
}


class StatusLine(Panel):
    """One line: participant, protocol, world, human, and what state the run is in."""

    DEFAULT_CSS = "StatusLine { height: 1; padding: 0 1; }"

    def show(
        self,
        *,
        pid: str,
        protocol: str,
        world: str,
        human: str,
        state: str,
        watchdog_cause: str | None = None,
        ended: bool = False,
        finished: bool = False,
        error: str | None = None,
    ) -> None:
        state = FINISHED if finished else state
        text, style = STATE_TEXT.get(state, (state, ""))
        if state == WATCHDOG and watchdog_cause:
            text = f"WATCHDOG STOP: {watchdog_cause} · robot held, set paused (space resumes)"
        if ended and not finished and not error:
            text, style = "stopped: continue later with --resume", "yellow"
        self.update(
            Text.assemble(
                (f" {pid} ", "bold"),
                f" protocol {protocol} · world {world} · human {human} · ",
                (text, style),
            )
        )
