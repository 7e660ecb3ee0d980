"""What the sweep report must not hide: runs censored before an event, and measures at a bound.

- Episodes-to-an-event measures (learning pace, readaptation, switch uptake) are None for a run
  that never reached the event. That run is censored at the episodes it was watched for, not
  missing: `censored_cell` gives the Kaplan-Meier median and restricted mean over every run of
  a cell with the count of censored ones (core/survival.py).
- A bounded measure whose cell mean sits within 5 % of its range from a bound cannot move
  further that way; `bound_flag` names it ("ceiling", "floor"), and for set 1 performance at a
  bound the learning measures cannot show learning (docs/sweeps.md).
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from typing import Any, Final

from colearn_cli.core.survival import CensoredTimes, censored_times
from colearn_cli.sweeps.measures import switch_episode

#: measures that count episodes until something happens, censored where it never does
CENSORED: Final = ("learning_pace", "readaptation", "switch_uptake")
#: a mean within this fraction of the range from a bound is at the floor or ceiling
BOUND_MARGIN: Final = 0.05
#: set 1 performance at a bound leaves these nothing to show
NEEDS_ROOM: Final = ("learning_pace", "final_performance")


def follow_up(measure: str, run: Mapping[str, Any]) -> float | None:
    """Episodes a run was watched for the measure's event (None: the event cannot happen)."""
    episodes = run["measures"].get("episodes")
    if measure not in CENSORED or episodes is None:
        return None
    if measure == "learning_pace":
        return float(episodes)
    switch_at = switch_episode(run["profile"])
    if switch_at is None or switch_at > episodes:
        return None  # the human never switches: there is nothing to readapt to
    return float(episodes - switch_at + 1)


def censored_cell(measure: str, runs: Sequence[Mapping[str, Any]]) -> CensoredTimes | None:
    """Kaplan-Meier over a cell's runs: reached at the measure's value, else censored at the
    run's follow-up. None for a measure that is not a time to an event."""
    if measure not in CENSORED:
        return None
    times, reached = [], []
    for r in runs:
        value = r["measures"].get(measure)
        if value is not None:
            times.append(float(value))
            reached.append(True)
        elif (f := follow_up(measure, r)) is not None:
            times.append(f)
            reached.append(False)
    return censored_times(times, reached)


def bound_flag(mean: float | None, low: float | None, high: float | None) -> str | None:
    """'ceiling' or 'floor' when a bounded measure's mean is within BOUND_MARGIN of a bound."""
    if mean is None or low is None or high is None or high <= low:
        return None
    span = high - low
    if mean >= high - BOUND_MARGIN * span:
        return "ceiling"
    if mean <= low + BOUND_MARGIN * span:
        return "floor"
    return None
