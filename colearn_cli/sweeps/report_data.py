"""What the sweep report reads and computes: the finished runs of a sweep (`SweepRuns`), one
summary cell per variant, profile and measure (`Summary`), and each measure's natural range."""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any


@dataclass(frozen=True)
class Summary:
    variant: str
    profile: str
    measure: str
    n: int  # runs where the measure is defined
    runs: int  # runs in the cell
    mean: float | None
    sd: float | None
    ci_lo: float | None
    ci_hi: float | None
    # a time to an event (sweeps/censoring.py): Kaplan-Meier over every run, censored included
    km_median: float | None = None
    km_restricted_mean: float | None = None
    km_tau: float | None = None
    censored: int | None = None
    bound: str | None = None  # "ceiling" / "floor": the mean sits at the measure's bound


@dataclass(frozen=True)
class SweepRuns:
    name: str
    variants: list[str]  # labels in plan order
    profiles: list[str]
    reference: str | None
    planned: int
    runs: list[dict[str, Any]]  # finished runs: participant_id, variant, profile, seed, measures


#: the range a measure's values can take, (low, high) with None for unbounded; the figures clip
#: the drawn CI whiskers to it (a t interval of a percentage can reach past 0 % or 100 % with
#: few runs), summary.csv keeps the interval as computed
NATURAL_RANGE: dict[str, tuple[float | None, float | None]] = {
    "learning_pace": (0.0, None),
    "readaptation": (0.0, None),
    "switch_uptake": (0.0, None),
    "first_performance": (0.0, 100.0),
    "final_performance": (0.0, 100.0),
    "dominant_strategy_share": (0.0, 1.0),
    "strategy_entropy": (0.0, math.log2(3)),  # three strategies
    "robot_liability_share": (0.0, 1.0),
    "liability_trend": (None, None),
    "ps_sign_changes": (0.0, None),
    "episodes": (0.0, None),
}


def natural_range(measure: str) -> tuple[float | None, float | None]:
    return NATURAL_RANGE.get(measure, (None, None))
