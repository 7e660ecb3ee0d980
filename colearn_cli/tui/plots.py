"""The participant's figures as terminal plots (textual-plotext), to look at without leaving the study.

`ParticipantPlots` is a widget with the four figures of `colearn report` drawn in the terminal
(performance and perceived fluency per set, strategy shares per set, relative liability per
set, P_palm_up and P_palm_down over the episodes) and the episode strip as coloured dots.
`PlotsScreen` wraps it with keys: `r` reloads, `escape` closes. The console binds a key that
pushes `PlotsScreen(load)`, where `load()` returns fresh `report.ParticipantData` (e.g.
`lambda: load_participant(store, pid)`). The numbers are the report's (core.metrics).
A figure with nothing to draw yet (no episodes, all aborted, or no P_s with a flat Q-table)
shows a message in its frame instead, so the screen opens before the first episode.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any, ClassVar

from rich.text import Text
from textual.app import App, ComposeResult
from textual.binding import Binding, BindingType
from textual.containers import Grid, Vertical
from textual.screen import Screen
from textual.widgets import Footer, Static
from textual_plotext import PlotextPlot

from colearn_cli.analysis.report import (
    LIABILITY_COLOURS,
    STRATEGY_COLOURS,
    STRATEGY_LABELS,
    ParticipantData,
    strip_category,
)
from colearn_cli.core import metrics
from colearn_cli.store import questionnaire as qs

LoadData = Callable[[], ParticipantData]

# plotext colour names nearest the report's palette
_TERM = {
    "S1": "blue+",
    "S2": "orange+",
    "S3": "green+",
    "robot": "gray",
    "human": "white",
    "perf": "red+",
    "fluency": "cyan+",
}


def _value(v: float | None) -> float:
    return float("nan") if v is None else float(v)


def _finite(values: list[float]) -> bool:
    """Whether a series has a point to draw: plotext drops NaN, and a labelled series left with no
    point at all makes its legend raise an IndexError when the figure is built."""
    return any(v == v for v in values)  # NaN != NaN


NO_EPISODES = "no episodes yet"


def _no_data(plt: Any, message: str) -> None:
    """The message in the middle of an empty frame, instead of a figure (as report._no_data)."""
    plt.xlim(0, 1)
    plt.ylim(0, 1)
    plt.xticks([])
    plt.yticks([])
    for i, line in enumerate(message.splitlines()):
        plt.text(line, 0.5, 0.55 - 0.15 * i, alignment="center", color="gray")


def _empty_message(d: ParticipantData) -> str:
    if not d.episodes:
        return NO_EPISODES
    return "no finished episodes yet (all aborted)"


class FigurePlot(PlotextPlot):
    """One of the report's figures in the terminal; `draw(plt, data)` does the plotting."""

    def __init__(self, draw: Callable[[Any, ParticipantData], None], *, id: str) -> None:  # noqa: A002
        super().__init__(id=id)
        self._draw = draw
        self._data: ParticipantData | None = None

    def show(self, data: ParticipantData) -> None:
        self._data = data
        self.plt.clear_figure()
        self._draw(self.plt, data)
        self.refresh()


def draw_performance(plt: Any, d: ParticipantData) -> None:
    sets = list(d.sets)
    perf = [
        _value(d.measures[s].performance_rate) if s in d.measures else float("nan") for s in sets
    ]
    fluency = [_value(d.perception.get(s, {}).get(qs.OVERALL)) for s in sets]
    plt.title("Performance rate (%, left) and perceived fluency (1-7, right) per set")
    if not _finite(perf):
        _no_data(plt, _empty_message(d))
        return
    plt.plot(sets, perf, marker="dot", color=_TERM["perf"], label="performance %")
    if _finite(fluency):  # some set answered
        plt.plot(
            sets, fluency, marker="dot", color=_TERM["fluency"], label="fluency 1-7", yside="right"
        )
    plt.ylim(0, 100, yside="left")
    plt.ylim(1, 7, yside="right")
    plt.xticks(sets, [f"set {s}" for s in sets])


def draw_strategies(plt: Any, d: ParticipantData) -> None:
    sets = [s for s in d.sets if s in d.measures]
    plt.title("Strategies: share of the successes per set (%)")
    if not sets:
        _no_data(plt, _empty_message(d))
        return
    shares = [
        [100 * (d.measures[s].strategy_shares.get(n) or 0.0) for s in sets]
        for n in metrics.STRATEGY_NAMES
    ]
    plt.stacked_bar(
        [f"set {s}" for s in sets],
        shares,
        labels=[STRATEGY_LABELS[n] for n in metrics.STRATEGY_NAMES],
        color=[_TERM[n] for n in metrics.STRATEGY_NAMES],
    )
    plt.ylim(0, 100)


def draw_liability(plt: Any, d: ParticipantData) -> None:
    sets = [s for s in d.sets if s in d.measures]
    plt.title("Relative liability: share of the failures per set (%)")
    if not sets:
        _no_data(plt, _empty_message(d))
        return
    robot = [100 * (d.measures[s].liability_shares.get("robot") or 0.0) for s in sets]
    human = [100 * (d.measures[s].liability_shares.get("human") or 0.0) for s in sets]
    plt.stacked_bar(
        [f"set {s} ({d.measures[s].failures})" for s in sets],
        [robot, human],
        labels=["robot liable", "human liable"],
        color=[_TERM["robot"], _TERM["human"]],
    )
    plt.ylim(0, 100)


def draw_preference(plt: Any, d: ParticipantData) -> None:
    series = metrics.preference_series(d.episodes)
    plt.title("P_s = Q(drop) - Q(serve) after every episode (> 0: drop preferred)")
    if not series:
        _no_data(plt, NO_EPISODES)
        return
    episodes = [e for e, *_ in series]
    ups, downs = [_value(r[2]) for r in series], [_value(r[3]) for r in series]
    if not _finite(ups) and not _finite(downs):
        _no_data(plt, "no P_s: a flat Q-table (decomposition = false)\nhas no approach phase")
        return
    for values, colour, label in (
        (ups, _TERM["S1"], "P_palm_up"),
        (downs, _TERM["S2"], "P_palm_down"),
    ):
        if _finite(values):
            plt.plot(episodes, values, color=colour, label=label)
    plt.hline(0, "gray")
    seen: set[int] = set()
    for episode, set_index, *_ in series:
        if set_index not in seen:
            seen.add(set_index)
            if len(seen) > 1:
                plt.vline(episode - 0.5, "gray")
    plt.xlabel("episode (vertical lines: set boundaries)")


STRIP_SYMBOLS = {"aborted": ("x", "white")}


def strip_text(d: ParticipantData) -> Text:
    """Appendix A in text: a row per set, a dot per episode, coloured like the report."""
    colours = {**STRATEGY_COLOURS, **LIABILITY_COLOURS, "unknown": "#e6e6e6", "S?": "#9467bd"}
    text = Text()
    for s in d.sets:
        text.append(f"set {s}  ", style="bold")
        for row in (e for e in d.episodes if e["set_index"] == s):
            category = strip_category(row)
            symbol, colour = STRIP_SYMBOLS.get(category, ("●", colours.get(category, "white")))
            text.append(symbol, style=colour)
        text.append("\n")
    for key, label in (
        ("S1", "S1"),
        ("S2", "S2"),
        ("S3", "S3"),
        ("robot", "robot liable"),
        ("human", "human liable"),
    ):
        text.append("● ", style=colours[key])
        text.append(f"{label}   ")
    text.append("x aborted")
    return text


class ParticipantPlots(Vertical):
    """The participant's figures in a 2 x 2 grid, the episode strip below."""

    DEFAULT_CSS = """
    ParticipantPlots { height: 1fr; }
    ParticipantPlots #plots-title { height: auto; padding: 0 1; text-style: bold; }
    ParticipantPlots Grid { grid-size: 2 2; height: 1fr; }
    ParticipantPlots #plot-strip { height: auto; padding: 0 1; }
    """

    def compose(self) -> ComposeResult:
        yield Static("", id="plots-title")
        with Grid():
            yield FigurePlot(draw_performance, id="plot-performance")
            yield FigurePlot(draw_strategies, id="plot-strategies")
            yield FigurePlot(draw_liability, id="plot-liability")
            yield FigurePlot(draw_preference, id="plot-preference")
        yield Static("", id="plot-strip")

    def show(self, data: ParticipantData) -> None:
        count = f"{len(data.episodes)} episodes" if data.episodes else NO_EPISODES
        self.query_one("#plots-title", Static).update(f"{data.title}: {count}")
        for plot in self.query(FigurePlot):
            plot.show(data)
        self.query_one("#plot-strip", Static).update(strip_text(data))


class PlotsScreen(Screen[None]):
    """The participant's figures; `r` reloads from the store, escape goes back to the study."""

    BINDINGS: ClassVar[list[BindingType]] = [
        Binding("r", "reload", "Reload"),
        Binding("escape", "close", "Back"),
    ]

    def __init__(self, load: LoadData, name: str | None = None) -> None:
        super().__init__(name=name)
        self._load = load

    def compose(self) -> ComposeResult:
        yield ParticipantPlots()
        yield Footer()

    def on_mount(self) -> None:
        self.action_reload()

    def action_reload(self) -> None:
        self.query_one(ParticipantPlots).show(self._load())

    def action_close(self) -> None:
        self.dismiss(None)


class PlotsApp(App[None]):
    """The plots alone, e.g. `python -m colearn_cli.tui.plots DB PARTICIPANT`."""

    def __init__(self, load: LoadData) -> None:
        super().__init__()
        self._load = load

    def on_mount(self) -> None:
        self.push_screen(PlotsScreen(self._load), lambda _: self.exit())


if __name__ == "__main__":  # pragma: no cover - a manual look
    import sys

    from colearn_cli.analysis.report import load_participant
    from colearn_cli.store import Store

    with Store(sys.argv[1]) as store:
        PlotsApp(lambda: load_participant(store, sys.argv[2])).run()
