"""Each set so far in one row: episodes, performance rate and the liability split (core.metrics)."""

from __future__ import annotations

from typing import Any

from rich.text import Text

from colearn_cli.core.metrics import measures
from colearn_cli.tui.panels.base import Panel


def _pct(share: float | None) -> str:
    return "-" if share is None else f"{share * 100:.0f} %"


HEAD = f"{'set':>3}{'ep':>4}{'perf':>6}{'robot':>6}{'human':>6}"


def perf_text(rows: list[dict[str, Any]], pid: str) -> Text:
    """A row per set: episodes, performance rate, and the robot- and human-liable shares of the
    failures; a line under it counts the aborted episodes (they are in no rate). 25 columns."""
    sets = sorted({r["set_index"] for r in rows})
    if not sets:
        return Text("no episodes yet")
    text = Text(HEAD + "\n", style="bold")
    aborted = []
    for s in sets:
        ms = measures([r for r in rows if r["set_index"] == s], pid, s)
        rate = "-" if ms.performance_rate is None else f"{ms.performance_rate:.0f} %"
        robot = _pct(ms.liability_shares.get("robot"))
        human = _pct(ms.liability_shares.get("human"))
        text.append(f"{s:>3}{ms.episodes:>4}{rate:>6}{robot:>6}{human:>6}\n", style="")
        if ms.aborted:
            aborted.append(f"set {s}: {ms.aborted}")
    if aborted:
        text.append("aborted " + ", ".join(aborted), style="yellow")
    text.rstrip()
    return text


class PerfSummary(Panel):
    """The report's per-set measures for the episodes stored so far."""

    DEFAULT_CSS = "PerfSummary { height: auto; border: round $panel; padding: 0; }"

    def on_mount(self) -> None:
        self.border_title = "per set: perf., liable"

    def show(self, rows: list[dict[str, Any]], pid: str) -> None:
        self.update(perf_text(rows, pid))
