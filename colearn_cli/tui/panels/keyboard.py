"""--human keyboard: where the person's simulated hand is, by the keys that move it."""

from __future__ import annotations

from typing import Any

from textual.widgets import Static


class KeyboardPanel(Static):
    """The keyboard human's hand: in or out, palm, grasp, pull, and the asteroid."""

    DEFAULT_CSS = "KeyboardPanel { height: auto; padding: 0 1; color: $warning; }"

    def show(self, keys: Any) -> None:
        k = keys
        self.update(
            f"your hand: {'IN' if k.hand else 'out'} · palm {'up' if k.palm_up else 'down'} · "
            f"{'grasping' if k.grasp else 'not grasping'} · {'PULLING' if k.pull else 'not pulling'} · "
            f"asteroid {'tracked' if k.tracking else 'LOST'}   (h u g p t)"
        )
