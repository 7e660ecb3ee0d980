"""The robot's Q-tables, one per phase, values coloured by sign, the current choice highlighted."""

from __future__ import annotations

from typing import Any

import numpy as np
from rich.table import Table
from rich.text import Text
from textual.app import ComposeResult
from textual.containers import Horizontal
from textual.widgets import Static


def q_table(
    title: str,
    agent_shape: Any,
    index: dict,
    phase: str,
    q: np.ndarray,
    current: tuple[str, str, str] | None,
    expand: bool = False,
) -> Table:
    """One phase's Q-table: values coloured by sign, the current (state, action) highlighted."""
    actions = agent_shape.actions[phase]
    t = Table(
        title=title,
        title_justify="left",
        expand=expand,
        padding=(0, 0),
        show_edge=False,
        pad_edge=False,
        box=None,
        header_style="bold underline",
    )  # no rules and one space before each action: the three tables fit 100 columns
    t.add_column("state", style="dim")
    for a in actions:
        t.add_column(f" {a}", justify="right", ratio=1 if expand else None)
    for s in agent_shape.states[phase]:
        cells: list[Text | str] = [s]
        for a in actions:
            v = float(q[index[(phase, s, a)]])
            style = "green" if v > 0 else ("red" if v < 0 else "dim")
            if current is not None and current == (phase, s, a):
                style = f"bold reverse {style}"
            elif current is not None and current[:2] == (phase, s):
                style = f"underline {style}"
            cells.append(Text(f" {v:.2f}", style=style))
        t.add_row(*cells)
    return t


class QTables(Horizontal):
    """The agent's tables side by side (`#q-PHASE` each); only a changed table is redrawn.
    Spread (a wide terminal), the tables share the whole width."""

    DEFAULT_CSS = """
    QTables { height: auto; max-height: 12; padding: 0; border: round $panel; overflow-x: auto; }
    QTables .qtable { width: auto; margin: 0 0 0 1; }
    QTables.-spread .qtable { width: 1fr; }
    """

    def __init__(self, agent: Any, *, id: str | None = None) -> None:  # noqa: A002
        super().__init__(id=id)
        self.agent = agent
        self._phase_index: dict[str, list[int]] = {}
        self._drawn: dict[str, tuple] = {}
        self.spread = False

    def set_spread(self, spread: bool) -> None:
        if spread != self.spread:
            self.spread = spread
            self.set_class(spread, "-spread")
            self._drawn.clear()  # every table again, at its new width

    def compose(self) -> ComposeResult:
        for phase in self.agent.shape.phases:
            yield Static("", id=f"q-{phase}", classes="qtable")

    def show(
        self, q: np.ndarray, current: tuple[str, str, str] | None, phase_now: str | None
    ) -> None:
        """Redraw only the phases whose values or highlight changed (rendering a table is the
        console's most expensive step)."""
        agent = self.agent
        for phase in agent.shape.phases:
            idx = self._phase_index.setdefault(
                phase, [i for i, e in enumerate(agent.entries) if e[0] == phase]
            )
            mark = current if current is not None and current[0] == phase else None
            key = (tuple(float(q[i]) for i in idx), mark, phase == phase_now, self.spread)
            if self._drawn.get(phase) == key:
                continue
            self._drawn[phase] = key
            title = f"{phase}{' ◀' if phase == phase_now else ''}"
            self.query_one(f"#q-{phase}", Static).update(
                q_table(title, agent.shape, agent.index, phase, q, mark, expand=self.spread)
            )
