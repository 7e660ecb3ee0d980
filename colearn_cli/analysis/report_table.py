"""The per-participant, per-set table printed after a study (a rich Table)."""

from __future__ import annotations

from collections.abc import Sequence

from rich.table import Table

from colearn_cli.core.metrics import per_set
from colearn_cli.store import Store


def _pct(x: float | None) -> str:
    return "-" if x is None else f"{100 * x:.0f}%"


def _num(x: float | None) -> str:
    return "-" if x is None else f"{x:+.2f}"


def study_table(store: Store, participant_ids: Sequence[str]) -> Table:
    table = Table(title="colearn: per participant and set")
    for col in (
        "participant",
        "set",
        "episodes",
        "perf.",
        "S1",
        "S2",
        "S3",
        "robot",
        "human",
        "P_palm_up",
        "P_palm_down",
    ):
        table.add_column(col, justify="left" if col == "participant" else "right", no_wrap=True)
    table.caption = (
        "perf.: successes / episodes; S1-S3: shares of the successes; robot/human: "
        "shares of the failures each was liable for; P_s: Q(drop) - Q(serve) after the set"
    )
    for pid in participant_ids:
        rows = store.episodes_with_overrides(pid)
        for m in per_set(rows):
            table.add_row(
                pid,
                str(m.set_index),
                str(m.episodes),
                "-" if m.performance_rate is None else f"{m.performance_rate:.0f}%",
                *(_pct(m.strategy_shares[s]) for s in ("S1", "S2", "S3")),
                _pct(m.liability_shares["robot"]),
                _pct(m.liability_shares["human"]),
                _num(m.final_p_palm_up),
                _num(m.final_p_palm_down),
            )
    return table
