"""The console's keys: what each does to the run, and where and when it works.

`ConsoleKeys` is the App half that acts (tui/console.py, its subclass, draws): each action calls
one LiveRun method that returns at once, or pushes one of tui/dialogs.py's screens.

One quitting rule on every screen: q asks "quit? y/n" (ctrl+q on screens where you type: a
note, an override reason, the interview); during an episode quitting waits (q is shown dimmed:
pause with space, or stop with e). Keys are in the footer only where they work; a key that
exists on a screen but cannot act at this moment is shown dimmed.
"""

from __future__ import annotations

import time
from typing import ClassVar

from textual.app import App
from textual.binding import Binding, BindingType
from textual.widgets import Input, TextArea

from colearn_cli.live.runner import (
    BETWEEN,
    FINISHED,
    PAUSED,
    PAUSING,
    QUITTING,
    RUNNING,
    STOPPED,
    WAITING,
    WATCHDOG,
    LiveRun,
)
from colearn_cli.tui.console_state import ConsoleState
from colearn_cli.tui.dialogs import ConfirmQuit, NoteScreen, OverrideScreen, PlaceholderScreen
from colearn_cli.tui.key_table import CONSOLE_KEYS
from colearn_cli.tui.panels.log import EpisodeLog

#: the states in which space does something (start, pause, keep going, resume)
TOGGLE_STATES = (WAITING, RUNNING, PAUSING, PAUSED, STOPPED, WATCHDOG)
#: the experimenter's keys that act on the console screen only
CONSOLE_ONLY = ("toggle", "abort", "override", "note", "figures", "mark", "key_human")


class ConsoleKeys(App[None]):
    """The experimenter's (and the keyboard human's) keys."""

    BINDINGS: ClassVar[list[BindingType]] = [
        Binding(k.key, k.action, k.label, show=k.show, priority=k.priority) for k in CONSOLE_KEYS
    ]

    # set by ConsoleApp
    live: LiveRun
    now: ConsoleState
    keyboard: bool
    real_robot: bool
    _quitting: bool = False

    def _draw_status(self) -> None: ...
    def _draw_keyboard(self) -> None: ...
    def _draw_perf(self) -> None: ...

    # -- where and when a key works ---------------------------------------------------------
    def _typing(self) -> bool:
        """A screen where letters are text (q, e and the rest are typed, not keys)."""
        return isinstance(self.focused, (Input, TextArea))

    def check_action(self, action: str, parameters: tuple[object, ...]) -> bool | None:
        on_console = len(self.screen_stack) == 1
        run = self.live
        if action == "key_human":
            return self.keyboard and on_console and not self.now.ended
        if action == "mark":
            return self.real_robot and on_console and not self.now.ended
        if action == "quit_run":
            if self._typing() and not parameters:  # q is a letter there; ctrl+q still quits
                return False
            return True if self.now.ended or run.can_quit() else None
        if action == "estop":
            return not self.now.ended and run.state not in (FINISHED, QUITTING)
        if action in CONSOLE_ONLY:
            if not on_console or (self.now.ended and action in ("toggle", "abort")):
                return False
            if action == "toggle":
                return run.state in TOGGLE_STATES or None
            if action == "abort":
                return run.in_episode or None
        return True

    # -- the actions ------------------------------------------------------------------------
    def action_toggle(self) -> None:  # type: ignore[override]  # space, not DOMNode.toggle
        self.live.refusal = None
        if not self.live.toggle():
            self.notify(
                self.live.refusal or f"nothing to start or pause now ({self.live.state})",
                severity="warning",
            )
        self._draw_status()

    def action_abort(self) -> None:
        if self.live.abort_episode():
            self.notify(f"episode {self.now.episode} aborted: kept as aborted, not learned from")
        else:
            self.notify("no episode in progress", severity="warning")

    def action_estop(self) -> None:
        self.live.emergency_stop()
        self._draw_status()

    def action_note(self) -> None:
        wall, mono = self.live.clock.wall(), self.live.clock.now()
        stamp = time.strftime("%H:%M:%S", time.localtime(time.time()))
        heading = f"Note at {stamp} (set {self.now.set_index}, episode {self.now.episode or '-'})"

        def save(text: str | None) -> None:
            if text:
                self.live.add_note(text, wall=wall, mono=mono)
                self.notify(f"note stored ({stamp})")

        self.push_screen(NoteScreen(heading), save)

    def action_override(self) -> None:
        last = self.live.last_failure()
        if last is None:
            self.notify("no failure to override yet", severity="warning")
            return
        effective = last["override"] or last["liability"]
        other = "human" if effective == "robot" else "robot"
        heading = (
            f"Episode {last['episode']} failed; liability {effective}"
            f"{' (override)' if last['override'] else ' (automatic)'}.\n"
            f"Enter changes it to {other.upper()}."
        )

        def save(reason: str | None) -> None:
            if reason is None:
                return
            self.live.override_liability(last["episode"], other, reason or None)
            for r in self.now.rows:
                if r["episode"] == last["episode"]:
                    r["liability_override"] = other
            self.query_one(EpisodeLog).set_override(last["episode"], other)
            self._draw_perf()
            self.notify(
                f"episode {last['episode']}: liability {other} (automatic {last['liability']})"
            )

        self.push_screen(OverrideScreen(heading), save)

    def action_quit_run(self, key: str = "q") -> None:
        if isinstance(self.screen, ConfirmQuit):
            return  # it answers q itself
        if self.now.ended:
            self.push_screen(
                ConfirmQuit(
                    "Close the console?\n\nEverything is stored"
                    + ("; every set is done." if self.now.finished else "; --resume continues.")
                ),
                lambda yes: self.exit() if yes else None,
            )
            return
        if not self.live.can_quit():
            self.notify(
                "quit is possible between episodes: space pauses after this episode, e stops now",
                severity="warning",
                timeout=6,
            )
            return
        between = self.live.state == BETWEEN
        text = "Quit colearn run?\n\nEverything stored stays; continue later with --resume" + (
            " (it opens this questionnaire first)." if between else "."
        )

        def answer(yes: bool | None) -> None:
            if yes and self.live.quit():
                self._quitting = True
                self._draw_status()

        self.push_screen(ConfirmQuit(text), answer)

    def action_figures(self) -> None:
        """The report's figures of this participant so far (tui/plots.py); escape returns."""
        try:
            from colearn_cli.analysis.report import load_participant
            from colearn_cli.tui.plots import PlotsScreen
        except ImportError:
            self.push_screen(
                PlaceholderScreen("Figures (placeholder: tui/plots.py is missing). Enter returns.")
            )
            return
        live = self.live
        if live.ops.last_episode(live.pid) == 0:
            self.notify("no episodes yet: the figures come after the first one", severity="warning")
            return
        self.push_screen(PlotsScreen(lambda: load_participant(live.ops, live.pid)))

    def action_mark(self, outcome: str) -> None:
        """The experimenter's mark of the object on the real robot (overrides the inference)."""
        words = {"success": "handed over", "drop": "dropped"}
        if self.live.mark_object(outcome):
            self.notify(f"episode {self.now.episode}: object marked {words.get(outcome, outcome)}")
        else:
            self.notify(
                "marks are for an episode in progress (after the button)", severity="warning"
            )

    def action_key_human(self, what: str) -> None:
        self.live.human.toggle(what)
        self._draw_keyboard()
