"""The console's keys: what each does to the run, and on which screen it works.

`ConsoleKeys` is the half of ConsoleApp that acts (tui/console.py draws): each action calls one
LiveRun method that returns at once, or pushes one of tui/dialogs.py's screens. `BINDINGS` is
ConsoleApp's key table (Textual reads BINDINGS from the App class itself).
"""

from __future__ import annotations

import time
from typing import TYPE_CHECKING

from textual.binding import Binding, BindingType

from colearn_cli.tui.dialogs import ConfirmQuit, NoteScreen, OverrideScreen, PlaceholderScreen
from colearn_cli.tui.panels.log import EpisodeLog

if TYPE_CHECKING:
    from colearn_cli.tui.console import ConsoleApp

BINDINGS: list[BindingType] = [
    Binding("space", "toggle", "Start/pause"),
    Binding("a", "abort", "Abort episode"),
    Binding("o", "override", "Override liability"),
    Binding("n", "note", "Note"),
    Binding("e", "estop", "EMERGENCY STOP"),
    # from every screen, even while a note is being typed
    Binding("ctrl+e", "estop", "Emergency stop", show=False, priority=True),
    Binding("f", "figures", "Figures"),
    Binding("q", "quit_run", "Quit"),
    Binding("ctrl+q", "quit_run", "Quit", show=False, priority=True),
    Binding("h", "key_human('hand')", "Hand in/out"),
    Binding("u", "key_human('palm_up')", "Palm"),
    Binding("g", "key_human('grasp')", "Grasp"),
    Binding("p", "key_human('pull')", "Pull"),
    Binding("t", "key_human('tracking')", "Track"),
    # --world ros: the experimenter's judgement of the object (the real robot cannot feel it)
    Binding("s", "mark('success')", "Mark handed over"),
    Binding("x", "mark('drop')", "Mark dropped"),
]


class ConsoleKeys:
    """The experimenter's (and the keyboard human's) keys; mixed into ConsoleApp."""

    def check_action(self: ConsoleApp, action: str, parameters: tuple[object, ...]) -> bool | None:
        if action == "key_human":
            return self.keyboard and self.screen is self.screen_stack[0]
        if action == "mark":
            return self.real_robot and self.screen is self.screen_stack[0]
        if action in ("toggle", "abort", "override", "note", "estop", "quit_run", "figures"):
            if action in ("quit_run", "estop"):
                return True  # the emergency stop works on every screen
            return len(self.screen_stack) == 1  # only on the console itself
        return True

    def action_toggle(self: ConsoleApp) -> None:
        self.live.refusal = None
        if not self.live.toggle():
            self.notify(
                self.live.refusal or f"nothing to start or pause now ({self.live.state})",
                severity="warning",
            )
        self._draw_status()

    def action_abort(self: ConsoleApp) -> None:
        if self.live.abort_episode():
            self.notify(f"episode {self.episode} aborted: kept as aborted, not learned from")
        else:
            self.notify("no episode in progress", severity="warning")

    def action_estop(self: ConsoleApp) -> None:
        self.live.emergency_stop()
        self._draw_status()

    def action_note(self: ConsoleApp) -> None:
        wall, mono = self.live.clock.wall(), self.live.clock.now()
        stamp = time.strftime("%H:%M:%S", time.localtime(time.time()))
        heading = f"Note at {stamp} (set {self.set_index}, episode {self.episode or '-'})"

        def save(text: str | None) -> None:
            if text:
                self.live.add_note(text, wall=wall, mono=mono)
                self.notify(f"note stored ({stamp})")

        self.push_screen(NoteScreen(heading), save)

    def action_override(self: ConsoleApp) -> None:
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
            for r in self.rows:
                if r["episode"] == last["episode"]:
                    r["liability_override"] = other
            self.query_one(EpisodeLog).set_override(last["episode"], other)
            self._draw_perf()
            self.notify(
                f"episode {last['episode']}: liability {other} (automatic {last['liability']})"
            )

        self.push_screen(OverrideScreen(heading), save)

    def action_quit_run(self: ConsoleApp) -> None:
        if self.ended:
            self.exit()
            return
        if len(self.screen_stack) > 1 and not isinstance(self.screen, ConfirmQuit):
            self.notify("finish or cancel this screen first", severity="warning")
            return
        if not self.live.can_quit():
            self.notify(
                "quit is possible between episodes: space pauses after this episode, e stops now",
                severity="warning",
                timeout=6,
            )
            return

        def answer(yes: bool | None) -> None:
            if yes and self.live.quit():
                self._quitting = True
                self._draw_status()

        self.push_screen(ConfirmQuit(), answer)

    def action_figures(self: ConsoleApp) -> None:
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

    def action_mark(self: ConsoleApp, outcome: str) -> None:
        """The experimenter's mark of the object on the real robot (overrides the inference)."""
        words = {"success": "handed over", "drop": "dropped"}
        if self.live.mark_object(outcome):
            self.notify(f"episode {self.episode}: object marked {words.get(outcome, outcome)}")
        else:
            self.notify(
                "marks are for an episode in progress (after the button)", severity="warning"
            )

    def action_key_human(self: ConsoleApp, what: str) -> None:
        self.live.human.toggle(what)
        self._draw_keyboard()
