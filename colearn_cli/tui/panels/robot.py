"""--world ros: where the real arm is, and a watchdog stop in plain words until it is resumed."""

from __future__ import annotations

from typing import Any

from rich.text import Text

from colearn_cli.tui.panels.base import Panel


class RobotPanel(Panel):
    """The arm's location, orientation and action; the watchdog's cause while it holds the arm."""

    DEFAULT_CSS = "RobotPanel { height: auto; padding: 0 1; }"

    def show(self, state: dict[str, Any] | None, cause: str | None) -> None:
        st = state or {}
        parts: list[Any] = [
            "robot: ",
            (str(st.get("location") or "-"), "bold"),
            f" · turned {st.get('orientation') or '-'} · action {st.get('action') or '-'}"
            "   (s: mark handed over, x: mark dropped)",
        ]
        if cause is not None:
            parts += [
                "\n",
                ("WATCHDOG STOPPED THE ROBOT: ", "bold white on red"),
                (cause, "bold red"),
                "  (it stays still; space resumes once the cause is fixed)",
            ]
        self.update(Text.assemble(*parts))
