"""The episode log: one row per stored episode, newest at the bottom."""

from __future__ import annotations

from typing import Any

from rich.text import Text
from textual.widgets import DataTable

COLUMNS = ("#", "set", "outcome", "score", "strategy", "liability", "override", "steps", "ε")
OUTCOME_STYLE = {"success": "green", "failure": "red", "aborted": "yellow"}


class EpisodeLog(DataTable):
    """The stored episodes (keyed by episode number); the override column can change later."""

    DEFAULT_CSS = "EpisodeLog { width: auto; height: 1fr; border: round $panel; }"
    can_focus = False  # the keys belong to the console, never to the log

    #: the space either side of a cell's text by the console's width: from 160 columns, where
    #: the Q-tables spread over the width too, the log's columns stand further apart, so the
    #: pane grows with the screen instead of staying at its narrowest beside a wide P plot
    PADDING_FROM: tuple[tuple[int, int], ...] = ((200, 3), (160, 2), (0, 1))

    def __init__(self, *, id: str | None = None) -> None:  # noqa: A002
        super().__init__(id=id, zebra_stripes=True, cursor_type="row", cell_padding=1)

    def fit(self, console_width: int) -> None:
        self.cell_padding = next(p for w, p in self.PADDING_FROM if console_width >= w)

    def on_mount(self) -> None:
        self._columns()

    def _columns(self) -> None:
        if not self.columns:  # rows may come before this widget's own mount event
            self.add_columns(*COLUMNS)

    def add_episode(self, row: dict[str, Any]) -> None:
        self._columns()
        self.add_row(
            str(row["episode"]),
            str(row["set_index"]),
            Text(row["outcome"], style=OUTCOME_STYLE.get(row["outcome"], "")),
            "-" if row["score"] is None else f"{row['score']:.1f}",
            row["strategy"] or "-",
            row["liability"] or "-",
            row.get("liability_override") or "",
            str(row["steps"]),
            f"{row['epsilon_after']:.3f}",
            key=str(row["episode"]),
        )
        self.scroll_end(animate=False)

    def set_override(self, episode: int, who: str) -> None:
        if str(episode) in self.rows:
            self.update_cell(str(episode), self.ordered_columns[6].key, who)
