"""`colearn run --help` names every key the console binds, from the console's own list."""

from __future__ import annotations

from textual.binding import Binding
from typer.testing import CliRunner

from colearn_cli.cli.main import app
from colearn_cli.tui.console import ConsoleApp


def _console_bindings() -> list[Binding]:
    bindings: list[Binding] = []
    for cls in ConsoleApp.__mro__:
        if cls.__module__.startswith("colearn_cli"):
            bindings += [b for b in cls.__dict__.get("BINDINGS", []) if isinstance(b, Binding)]
    return bindings


def test_run_help_names_every_console_key_with_what_it_does() -> None:
    res = CliRunner().invoke(app, ["run", "--help"], env={"COLUMNS": "400"}, terminal_width=400)
    assert res.exit_code == 0
    text = " ".join(res.output.split())
    bindings = _console_bindings()
    assert len(bindings) == 16  # the experimenter's, the keyboard human's and the ROS marks
    missing = [b.key for b in bindings if f" {b.key} " not in text]
    assert not missing, f"keys the console binds but `colearn run --help` does not name: {missing}"
    # what they do, as the experimenter reads it
    for phrase in (
        "space start/pause/resume",
        "e emergency stop",
        "ctrl+e emergency stop from any screen",
        "q quit (asks y/n)",
        "With --human keyboard: h hand in/out",
        "With --world ros: s mark the object handed over",
    ):
        assert phrase in text
