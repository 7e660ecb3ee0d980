"""What the robot sees and did last: the observation variables and the last action."""

from __future__ import annotations

from typing import Any

from rich.text import Text

from colearn_cli.tui.panels.base import Panel

OBS_NAMES = (
    ("hand_in_ws", "hand in workspace"),
    ("palm_up", "palm up"),
    ("displaced", "displaced"),
    ("partly_open", "partly open"),
    ("initial", "initial"),
)


class NowPanel(Panel):
    """The observation as lit and dim dots, and the last action (explored or greedy) with ε;
    between episodes they are marked as the episode that ended (`of_episode`)."""

    DEFAULT_CSS = "NowPanel { height: 2; }"

    def show(
        self,
        *,
        observation: dict[str, bool],
        last_action: str | None,
        explored: bool | None,
        epsilon: float,
        of_episode: int | None = None,
    ) -> None:
        parts: list[Any] = ["sees: "]
        for key, label in OBS_NAMES:
            on_ = observation.get(key)
            parts.append(("● " if on_ else "○ ", "green" if on_ else "dim"))
            parts.append((f"{label} ", "" if on_ else "dim"))
        how = "-" if explored is None else ("explored" if explored else "greedy")
        parts.append("\nlast action: ")
        parts.append((last_action or "-", "bold"))
        parts.append(f" ({how}) · ε {epsilon:.3f}")
        if of_episode is not None:
            parts.append((f" · last episode ({of_episode}), over", "italic yellow"))
        self.update(Text.assemble(*parts))
