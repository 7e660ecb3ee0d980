"""The console's keys as data: the one list the console binds and `colearn run --help` prints.

No Textual here, so that the help can name the keys without importing the UI; the console
(tui/console_keys.py) turns each row into a Textual Binding.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Final


@dataclass(frozen=True)
class ConsoleKey:
    key: str  # Textual's key name
    action: str  # the console's action (an ``action_...`` method, with its argument)
    label: str  # the footer's word
    does: str  # what the key does, for `colearn run --help`
    who: str = "console"  # console (the experimenter), keyboard (--human keyboard), ros
    show: bool = True  # in the footer
    priority: bool = False  # acts even while a dialog or a text field has the focus


CONSOLE_KEYS: Final[tuple[ConsoleKey, ...]] = (
    ConsoleKey("space", "toggle", "Start/pause", "start/pause/resume"),
    ConsoleKey("a", "abort", "Abort", "abort the episode"),
    ConsoleKey("o", "override", "Override", "override the last failure's liability"),
    ConsoleKey("n", "note", "Note", "note"),
    ConsoleKey("e", "estop", "EMERGENCY STOP", "emergency stop"),
    # from every screen, even while a note is being typed
    ConsoleKey(
        "ctrl+e",
        "estop",
        "Emergency stop",
        "emergency stop from any screen",
        show=False,
        priority=True,
    ),
    ConsoleKey("f", "figures", "Figures", "figures"),
    ConsoleKey("q", "quit_run", "Quit", "quit (asks y/n)"),
    ConsoleKey(
        "ctrl+q",
        "quit_run('ctrl')",
        "Quit",
        "quit where q is typed (a note, the interview)",
        show=False,
        priority=True,
    ),
    # the keyboard human's hand: its panel names them with what they do now
    ConsoleKey("h", "key_human('hand')", "Hand in/out", "hand in/out", "keyboard", show=False),
    ConsoleKey("u", "key_human('palm_up')", "Palm", "palm up/down", "keyboard", show=False),
    ConsoleKey("g", "key_human('grasp')", "Grasp", "grasp", "keyboard", show=False),
    ConsoleKey("p", "key_human('pull')", "Pull", "pull", "keyboard", show=False),
    ConsoleKey("t", "key_human('tracking')", "Track", "lose the asteroid", "keyboard", show=False),
    # --world ros: the experimenter's judgement of the object (the real robot cannot feel it)
    ConsoleKey("s", "mark('success')", "Handed over", "mark the object handed over", "ros"),
    ConsoleKey("x", "mark('drop')", "Dropped", "mark it dropped", "ros"),
)

_GROUPS: Final = (
    ("console", "Keys"),
    ("keyboard", "With --human keyboard"),
    ("ros", "With --world ros"),
)


def keys_help() -> str:
    """One paragraph naming every console key with what it does, group by group."""
    parts = []
    for who, title in _GROUPS:
        keys = ", ".join(f"{k.key} {k.does}" for k in CONSOLE_KEYS if k.who == who)
        parts.append(f"{title}: {keys}.")
    return " ".join(parts)
