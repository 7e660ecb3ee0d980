"""The set clock: which set of how many, and the time left in it in large digits."""

from __future__ import annotations

from textual.app import ComposeResult
from textual.containers import Vertical
from textual.widgets import Digits, Static


def mmss(seconds: float | None) -> str:
    if seconds is None:
        return "--:--"
    s = max(0, int(seconds + 0.999))  # a clock shows 00:01 until the last second is gone
    return f"{s // 60:02d}:{s % 60:02d}"


class SetClock(Vertical):
    """`Set N of M · left` over the minutes and seconds left in the set."""

    DEFAULT_CSS = """
    SetClock { width: 23; height: 6; padding: 0 1; border: round $accent; }
    SetClock #setclock-label { height: 1; }
    SetClock #setclock { width: auto; height: 3; }
    """

    _shown: tuple[str, str] | None = None

    def compose(self) -> ComposeResult:
        yield Static("", id="setclock-label")
        yield Digits("--:--", id="setclock")

    def show(self, set_index: int, sets: int, left: float | None) -> str:
        """Draw the clock; returns the text shown (`MM:SS`)."""
        label, text = f"Set {set_index} of {sets} · left", mmss(left)
        if (label, text) != self._shown:  # drawn 20 times a second; changes once a second
            self._shown = (label, text)
            self.query_one("#setclock-label", Static).update(label)
            self.query_one("#setclock", Digits).update(text)
        return text
