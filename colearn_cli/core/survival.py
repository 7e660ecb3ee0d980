"""Episodes-to-criterion with censoring: Kaplan-Meier's product-limit estimate (pure numpy).

A run that never reaches the learning criterion is not a missing value: it was watched for its
whole length without reaching it, so its time is *censored* at the episodes it ran. Dropping
such runs (averaging only those that reached the criterion) makes a slow learner look fast.
The median and the restricted mean below use every run; the count of censored runs is always
given with them (docs/sweeps.md, docs/report.md).

- survival S(t): the share of runs that have not reached the criterion after t episodes,
  S(t) = prod over event times t_i <= t of (1 - d_i / n_i) (d_i reached at t_i, n_i still at
  risk: not reached and not censored before t_i; a run censored at t_i counts as at risk);
- median: the smallest event time with S(t) <= 0.5; None when S stays above one half (more
  than half the runs never reached it: "not reached");
- restricted mean: the area under S from 0 to tau, the longest run's length by default (the
  mean episodes-to-criterion if every run were stopped at tau).
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np


def kaplan_meier(times: Sequence[float], reached: Sequence[bool]) -> list[tuple[float, float]]:
    """(event time, S just after it) at every time at which some run reached the criterion."""
    t = np.asarray(times, dtype=float)
    e = np.asarray(reached, dtype=bool)
    if t.shape != e.shape:
        raise ValueError("times and reached differ in length")
    out, s = [], 1.0
    for ti in np.unique(t[e]):
        at_risk = int(np.count_nonzero(t >= ti))
        d = int(np.count_nonzero((t == ti) & e))
        s *= 1.0 - d / at_risk
        out.append((float(ti), s))
    return out


def km_median(times: Sequence[float], reached: Sequence[bool]) -> float | None:
    for ti, s in kaplan_meier(times, reached):
        if s <= 0.5 + 1e-12:
            return ti
    return None


def restricted_mean(
    times: Sequence[float], reached: Sequence[bool], tau: float | None = None
) -> float | None:
    """The area under the Kaplan-Meier curve from 0 to `tau` (default: the longest time)."""
    if len(times) == 0:
        return None
    tau = float(max(times)) if tau is None else float(tau)
    area, prev_t, s = 0.0, 0.0, 1.0
    for ti, si in kaplan_meier(times, reached):
        if ti >= tau:
            break
        area += s * (ti - prev_t)
        prev_t, s = ti, si
    return area + s * (tau - prev_t)


@dataclass(frozen=True)
class CensoredTimes:
    """Times to an event over runs, some censored (never reached)."""

    runs: int
    reached: int
    median: float | None  # Kaplan-Meier; None: S stays above 0.5 (not reached by half)
    restricted_mean: float | None  # area under S up to tau
    tau: float | None

    @property
    def censored(self) -> int:
        return self.runs - self.reached

    def text(self, unit: str = "episodes") -> str:
        """One line: median, restricted mean, censored count."""
        if not self.runs:
            return "no runs"
        med = "not reached" if self.median is None else f"{self.median:g} {unit}"
        rm = "" if self.restricted_mean is None else f"{self.restricted_mean:.1f}"
        return (
            f"Kaplan-Meier median {med}, restricted mean {rm} (up to {self.tau:g}); "
            f"{self.censored} of {self.runs} censored (never reached)"
        )


def censored_times(
    times: Sequence[float], reached: Sequence[bool], tau: float | None = None
) -> CensoredTimes:
    """Every run counts: `times[i]` is when run i reached the criterion, or, where
    `reached[i]` is False, how long it ran without reaching it."""
    n = len(times)
    if n == 0:
        return CensoredTimes(0, 0, None, None, None)
    tau = float(max(times)) if tau is None else float(tau)
    return CensoredTimes(
        n,
        int(sum(bool(r) for r in reached)),
        km_median(times, reached),
        restricted_mean(times, reached, tau),
        tau,
    )
