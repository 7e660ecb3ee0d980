"""The console's small screens: a timestamped note, a liability override, quit, a placeholder."""

from __future__ import annotations

from typing import ClassVar

from textual import on
from textual.app import ComposeResult
from textual.binding import Binding, BindingType
from textual.containers import Vertical
from textual.screen import ModalScreen, Screen
from textual.widgets import Footer, Input, Static


class NoteScreen(ModalScreen[str | None]):
    """A timestamped note: the time is the moment the key was pressed."""

    BINDINGS: ClassVar[list[BindingType]] = [Binding("escape", "cancel", "Cancel")]
    DEFAULT_CSS = """
    NoteScreen { align: center middle; }
    #note-box { width: 70; height: auto; border: round $accent; padding: 1 2; background: $surface; }
    """

    def __init__(self, heading: str) -> None:
        super().__init__()
        self.heading = heading

    def compose(self) -> ComposeResult:
        with Vertical(id="note-box"):
            yield Static(self.heading)
            yield Input(placeholder="what happened (enter saves, escape cancels)", id="note-input")

    @on(Input.Submitted)
    def _submit(self, event: Input.Submitted) -> None:
        self.dismiss(event.value.strip() or None)

    def action_cancel(self) -> None:
        self.dismiss(None)


class OverrideScreen(ModalScreen[str | None]):
    """Change who is liable for the last failure; dismisses with the reason (may be empty)."""

    BINDINGS: ClassVar[list[BindingType]] = [Binding("escape", "cancel", "Cancel")]
    DEFAULT_CSS = """
    OverrideScreen { align: center middle; }
    #override-box { width: 74; height: auto; border: round $warning; padding: 1 2; background: $surface; }
    """

    def __init__(self, heading: str) -> None:
        super().__init__()
        self.heading = heading

    def compose(self) -> ComposeResult:
        with Vertical(id="override-box"):
            yield Static(self.heading)
            yield Input(
                placeholder="reason (optional); enter confirms, escape cancels", id="override-input"
            )

    @on(Input.Submitted)
    def _submit(self, event: Input.Submitted) -> None:
        self.dismiss(event.value.strip())

    def action_cancel(self) -> None:
        self.dismiss(None)


class ConfirmQuit(ModalScreen[bool]):
    """Quit? y (or q again) yes, n or escape no: the one question before every quit."""

    BINDINGS: ClassVar[list[BindingType]] = [
        Binding("y,q", "answer(True)", "Yes, quit"),
        Binding("n,escape", "answer(False)", "No"),
    ]
    DEFAULT_CSS = """
    ConfirmQuit { align: center middle; }
    #quit-box { width: 64; height: auto; border: round $error; padding: 1 2; background: $surface; }
    """

    def __init__(
        self,
        text: str = "Quit colearn run?\n\nEverything stored stays; continue later with --resume.",
    ) -> None:
        super().__init__()
        self.text = text

    def compose(self) -> ComposeResult:
        with Vertical(id="quit-box"):
            yield Static(self.text + "\n\ny: quit    n: stay")

    def action_answer(self, yes: bool) -> None:
        self.dismiss(yes)


class PlaceholderScreen(Screen[None]):
    """Stands in for a screen whose module is missing; records nothing."""

    BINDINGS: ClassVar[list[BindingType]] = [Binding("enter,escape", "done", "Continue")]

    def __init__(self, text: str) -> None:
        super().__init__()
        self.text = text

    def compose(self) -> ComposeResult:
        yield Static(self.text, id="placeholder")
        yield Footer()

    def action_done(self) -> None:
        self.dismiss(None)
