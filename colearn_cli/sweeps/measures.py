"""The per-run measures of a sweep (docs/sweeps.md), from one simulated participant's episodes.

Pure functions over episode rows (mappings with episode, set_index, outcome, strategy,
liability, p_palm_up, p_palm_down), so `colearn sweep report` can recompute them from any
database. A measure that is not reached or not defined for a run is None (NULL in SQLite).
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from typing import Any, Final

from colearn_cli.core.humans import PROFILES
from colearn_cli.core.metrics import (
    STRATEGY_NAMES,
    effective_liability,
    episodes_to_criterion,
    moving_success_rate,
    sign_changes,
)

#: the moving window (episodes) and the success share that count as "learned" (R2, R4)
WINDOW: Final = 10
CRITERION: Final = 0.8

#: name -> (unit, requirement, one line); the order of every table and figure
MEASURES: Final[dict[str, tuple[str, str, str]]] = {
    "learning_pace": (
        "episodes",
        "R2",
        "episodes until the 10-episode success rate first reaches 80 %",
    ),
    "readaptation": (
        "episodes",
        "R4",
        "episodes after the human's strategy switch until the rate recovers",
    ),
    "switch_uptake": (
        "episodes",
        "R4",
        "episodes after the switch until S2 (pulled) is most of a window's successes",
    ),
    "first_performance": (
        "%",
        "-",
        "successes / episodes in set 1 (at >= 95 % or <= 5 %: no room to show learning)",
    ),
    "final_performance": ("%", "-", "successes / episodes in the last set"),
    "dominant_strategy_share": (
        "share",
        "R1",
        "share of the most used strategy among the last set's successes",
    ),
    "strategy_entropy": (
        "bits",
        "R1",
        "entropy of S1/S2/S3 among the last set's successes (0 = one strategy)",
    ),
    "robot_liability_share": ("share", "R2", "robot-liable failures / failures, whole run"),
    "liability_trend": (
        "share/set",
        "R2",
        "slope of the robot-liable share of failures over the sets (0 = balanced pace)",
    ),
    "ps_sign_changes": ("count", "R4", "sign changes of P_palm_up plus P_palm_down over the run"),
    "episodes": ("episodes", "-", "episodes in the run (not aborted)"),
}


def switch_episode(profile: str) -> int | None:
    """The first episode (1-based) the simulated human plays after switching strategy, if it does."""
    p = PROFILES.get(profile)
    if p is None or p.switch_after is None:
        return None
    return p.switch_after + 1


def readaptation(
    outcomes: Sequence[str],
    switch_at: int | None,
    window: int = WINDOW,
    criterion: float = CRITERION,
) -> float | None:
    """Episodes after the switch until a window made only of post-switch episodes reaches the
    pre-switch rate (capped at the criterion); None if the run never switches or never recovers."""
    done = [o for o in outcomes if o != "aborted"]
    if switch_at is None or switch_at > len(done):
        return None
    before = moving_success_rate(done[: switch_at - 1], window)
    target = min(criterion, before[-1]) if before else criterion
    n = episodes_to_criterion(done[switch_at - 1 :], window, target)
    return None if n is None else float(n)


#: the strategy a switching human trains the robot to (the switcher turns to pulling: S2)
SWITCH_TARGET: Final = "S2"


def switch_uptake(
    rows: Sequence[Mapping[str, Any]],
    switch_at: int | None,
    window: int = WINDOW,
    target: str = SWITCH_TARGET,
) -> float | None:
    """Episodes after the switch until, in a full window of post-switch episodes, more than
    half of the successes are the strategy the human now trains (the robot has taken it up)."""
    done = [r for r in rows if r["outcome"] != "aborted"]
    if switch_at is None or switch_at > len(done):
        return None
    after = done[switch_at - 1 :]
    for k in range(window, len(after) + 1):
        succ = [r for r in after[k - window : k] if r["outcome"] == "success"]
        if succ and sum(r.get("strategy") == target for r in succ) > len(succ) / 2:
            return float(k)
    return None


def _entropy(counts: Sequence[int]) -> float | None:
    total = sum(counts)
    if total == 0:
        return None
    return -sum(c / total * math.log2(c / total) for c in counts if c) + 0.0


def _slope(xs: Sequence[float], ys: Sequence[float]) -> float | None:
    if len(xs) < 2:
        return None
    mx, my = sum(xs) / len(xs), sum(ys) / len(ys)
    sxx = sum((x - mx) ** 2 for x in xs)
    return sum((x - mx) * (y - my) for x, y in zip(xs, ys)) / sxx if sxx else None


def run_measures(rows: Sequence[Mapping[str, Any]], profile: str) -> dict[str, float | None]:
    """Every measure of MEASURES for one run's episode rows (any order)."""
    rows = sorted(rows, key=lambda r: r["episode"])
    done = [r for r in rows if r["outcome"] != "aborted"]
    outcomes = [r["outcome"] for r in done]
    out: dict[str, float | None] = dict.fromkeys(MEASURES)
    out["episodes"] = float(len(done))
    if not done:
        return out
    pace = episodes_to_criterion(outcomes, WINDOW, CRITERION)
    out["learning_pace"] = None if pace is None else float(pace)
    out["readaptation"] = readaptation(outcomes, switch_episode(profile))
    out["switch_uptake"] = switch_uptake(done, switch_episode(profile))

    first_set = min(r["set_index"] for r in done)
    first = [r for r in done if r["set_index"] == first_set]
    out["first_performance"] = 100.0 * sum(r["outcome"] == "success" for r in first) / len(first)
    last_set = max(r["set_index"] for r in done)
    last = [r for r in done if r["set_index"] == last_set]
    out["final_performance"] = 100.0 * sum(r["outcome"] == "success" for r in last) / len(last)
    counts = [
        sum(1 for r in last if r["outcome"] == "success" and r.get("strategy") == s)
        for s in STRATEGY_NAMES
    ]
    if sum(counts):
        out["dominant_strategy_share"] = max(counts) / sum(counts)
        out["strategy_entropy"] = _entropy(counts)

    failures = [r for r in done if r["outcome"] == "failure"]
    if failures:
        out["robot_liability_share"] = sum(
            effective_liability(r) == "robot" for r in failures
        ) / len(failures)
    xs, ys = [], []
    for s in sorted({r["set_index"] for r in failures}):
        in_set = [r for r in failures if r["set_index"] == s]
        xs.append(float(s))
        ys.append(sum(effective_liability(r) == "robot" for r in in_set) / len(in_set))
    out["liability_trend"] = _slope(xs, ys)

    ups = [r.get("p_palm_up") for r in done]
    downs = [r.get("p_palm_down") for r in done]
    if any(v is not None for v in ups + downs):
        out["ps_sign_changes"] = float(sign_changes(ups) + sign_changes(downs))
    return out
