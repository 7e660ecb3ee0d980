"""P = Q(drop) - Q(serve) for palm up and palm down after every stored episode (a terminal plot)."""

from __future__ import annotations

from typing import Any

from textual_plotext import PlotextPlot


class PreferencePlot(PlotextPlot):
    """The robot's drop-versus-serve preference over the episodes (> 0: drop preferred)."""

    DEFAULT_CSS = "PreferencePlot { height: 1fr; min-height: 8; border: round $panel; }"

    def on_mount(self) -> None:
        self.plt.title("P = Q(drop) - Q(serve)")

    def show(self, rows: list[dict[str, Any]]) -> None:
        plt = self.plt
        plt.clear_data()
        with_p = [r for r in rows if r.get("p_palm_up") is not None]
        if with_p:
            xs = [r["episode"] for r in with_p]
            plt.plot(xs, [r["p_palm_up"] for r in with_p], label="palm up")
            plt.plot(xs, [r["p_palm_down"] for r in with_p], label="palm down")
        self.refresh()
