"""The episode panel: the episode's number, phase, the secondary task's stage and its clock bar."""

from __future__ import annotations

from rich.text import Text

from colearn_cli.tui.panels.base import Panel

STAGE_TEXT = {
    None: "-",
    "reset": "waiting (robot going home)",
    "button": "holding the button",
    "running": "running",
    "done": "score shown",
}


def bar(used: float, length: float, width: int = 30) -> str:
    """The time left as a bar that empties, like the secondary task's red bar (thesis III-B.2)."""
    left = 0.0 if length <= 0 else max(0.0, min(1.0, 1.0 - used / length))
    full = round(left * width)
    return "█" * full + "░" * (width - full)


class EpisodePanel(Panel):
    """`Episode N · phase P · secondary task: STAGE` over the episode clock's red bar."""

    DEFAULT_CSS = "EpisodePanel { height: 2; }"

    def show(
        self,
        *,
        episode: int | None,
        phase: str | None,
        stage: str | None,
        score: float | None,
        used: float,
        length: float,
    ) -> None:
        shown = STAGE_TEXT.get(stage, stage)
        if stage == "done" and score is not None:
            shown = f"score shown: {score:+.1f}"
        elif stage == "done":
            shown = "aborted"
        head = f"Episode {episode if episode is not None else '-'}"
        self.update(
            Text.assemble(
                (head, "bold"),
                f" · phase {phase or '-'} · secondary task: {shown}\n",
                (bar(used, length), "red"),
                f" {max(0.0, length - used):4.1f} s left of {length:.0f} s",
            )
        )
