"""--human keyboard: where the person's simulated hand is, by the keys that move it."""

from __future__ import annotations

from typing import Any

from rich.text import Text

from colearn_cli.tui.panels.base import Panel


class KeyboardPanel(Panel):
    """The keyboard human's hand, each part with the key that changes it."""

    DEFAULT_CSS = "KeyboardPanel { height: auto; padding: 0 1; color: $warning; }"

    def show(self, keys: Any) -> None:
        k = keys
        parts: list[Any] = [("your hand  ", "bold")]
        for key, now, on in (
            ("h", "IN the workspace" if k.hand else "out", k.hand),
            ("u", f"palm {'up' if k.palm_up else 'down'}", True),
            ("g", "GRASPING" if k.grasp else "open", k.grasp),
            ("p", "PULLING" if k.pull else "not pulling", k.pull),
            ("t", "asteroid tracked" if k.tracking else "asteroid LOST", k.tracking),
        ):
            parts += [(f" {key} ", "reverse"), (f" {now}  ", "bold" if on else "")]
        self.update(Text.assemble(*parts))
