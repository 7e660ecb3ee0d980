"""Each set so far in one line: episodes, performance rate and the liability split (core.metrics)."""

from __future__ import annotations

from typing import Any

from textual.widgets import Static

from colearn_cli.core.metrics import measures


def perf_lines(rows: list[dict[str, Any]], pid: str) -> str:
    lines = []
    for s in sorted({r["set_index"] for r in rows}):
        ms = measures([r for r in rows if r["set_index"] == s], pid, s)
        rate = "-" if ms.performance_rate is None else f"{ms.performance_rate:.0f} %"
        lr, lh = ms.liability_shares.get("robot"), ms.liability_shares.get("human")
        split = "-" if lr is None else f"robot {lr * 100:.0f} % / human {lh * 100:.0f} %"
        lines.append(
            f"set {s}: {ms.episodes} ep, performance {rate}, liability {split}"
            + (f", {ms.aborted} aborted" if ms.aborted else "")
        )
    return "\n".join(lines) or "no episodes yet"


class PerfSummary(Static):
    """The report's per-set measures for the episodes stored so far."""

    DEFAULT_CSS = "PerfSummary { height: auto; border: round $panel; padding: 0 1; }"

    def show(self, rows: list[dict[str, Any]], pid: str) -> None:
        self.update(perf_lines(rows, pid))
