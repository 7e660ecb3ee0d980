"""The indicators for the design requirements R1..R5 (thesis section V) and a participant's summary.

`indicators` reads them off one participant's data (strategy convergence, the liability trend,
the shared-goal subscale, policy changes after set 2, coverage); `summary_section` writes the
participant's per-set table and the indicators as markdown for summary.md.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path

from colearn_cli.analysis.report_data import SHARED_GOAL, ParticipantData
from colearn_cli.core import metrics
from colearn_cli.core.metrics import Measures
from colearn_cli.store import questionnaire as qs


def _pct(value: float | None) -> str:
    return "–" if value is None else f"{value:.0f}%"


def _share(value: float | None) -> str:
    return "–" if value is None else f"{100 * value:.0f}%"


def _num(value: float | None, fmt: str = "+.2f") -> str:
    return (
        "–"
        if value is None or (isinstance(value, float) and math.isnan(value))
        else format(value, fmt)
    )


def _slope(points: Sequence[tuple[float, float]]) -> float | None:
    """Least-squares slope of y over x; None with fewer than two points."""
    if len(points) < 2:
        return None
    mx = sum(x for x, _ in points) / len(points)
    my = sum(y for _, y in points) / len(points)
    sxx = sum((x - mx) ** 2 for x, _ in points)
    return None if sxx == 0 else sum((x - mx) * (y - my) for x, y in points) / sxx


def dominant_strategy(m: Measures) -> tuple[str | None, float | None]:
    if not m.successes:
        return None, None
    name = max(metrics.STRATEGY_NAMES, key=lambda s: m.strategies.get(s, 0))
    return name, m.strategy_shares[name]


@dataclass(frozen=True)
class Indicators:
    """Quantitative indicators for the design requirements (thesis section V), for one participant."""

    r1_dominant: dict[int, tuple[str | None, float | None]]  # set -> (dominant strategy, its share)
    r1_converged: bool | None  # the last set's dominant strategy holds >= 70 % of its successes
    r2_robot_share: dict[int, float | None]  # set -> robot-liable share of failures
    r2_slope: float | None  # percentage points per set
    r2_episodes_to_criterion: int | None
    r3_shared_goal: dict[int, float]  # set -> shared-goal subscale
    r3_interviewed_q1: bool
    r4_sign_changes_after_set_2: dict[str, int]  # P_palm_up / P_palm_down
    r4_strategy_switch_late: bool | None  # dominant strategy differs between the last two sets
    r4_min_epsilon: float | None
    r5_states_seen: dict[str, tuple[int, int]]
    r5_variables_seen: dict[str, float]


CONVERGED_SHARE = 0.7
#: a share at or beyond these in set 1 leaves no room to show learning (floor / ceiling)
FLOOR, CEILING = 5.0, 95.0


def bound(percent: float | None) -> str | None:
    """'ceiling' (>= 95 %), 'floor' (<= 5 %) or None."""
    if percent is None:
        return None
    return "ceiling" if percent >= CEILING else "floor" if percent <= FLOOR else None


def never_moved(values: Sequence[float | None]) -> bool:
    """A preference that stayed at its first value in every episode (or was never recorded):
    its sign changes and its share say nothing about the robot's learning."""
    got = [v for v in values if v is not None]
    return not got or all(v == got[0] for v in got)


def _room(d: ParticipantData) -> str:
    """The R2 note on set 1: a performance at a bound cannot show learning."""
    first = d.measures.get(d.sets[0]) if d.sets else None
    where = bound(first.performance_rate if first else None)
    if first is None or where is None:
        return ""
    return (
        f" Set 1 performance {first.performance_rate:.0f}% is at the {where}: performance and "
        "the episodes to the criterion cannot show learning for this participant."
    )


def _pace(d: ParticipantData, reached: int | None) -> str:
    if reached is not None:
        return str(reached)
    n = sum(1 for e in d.episodes if e["outcome"] != "aborted")
    return f"not reached in {n} episodes (censored at {n})"


def _coverage(d: ParticipantData) -> str:
    """R5's variables: counts over the episodes not aborted; one that never varied says so."""
    if not d.variables_count:
        return ", ".join(f"{v} {_share(share)}" for v, share in d.variables_seen.items())
    parts = []
    for v, k in d.variables_count.items():
        flat = " (no variation: not informative)" if d.counted and k in (0, d.counted) else ""
        parts.append(f"{v} {k}/{d.counted} ({_share(k / d.counted if d.counted else None)}){flat}")
    left = f" ({d.aborted} aborted episode(s) left out)" if d.aborted else ""
    return ", ".join(parts) + left


def indicators(d: ParticipantData) -> Indicators:
    done = [s for s in d.sets if s in d.measures]
    dominant = {s: dominant_strategy(d.measures[s]) for s in done}
    with_successes = [s for s in done if dominant[s][0] is not None]
    converged = None
    if with_successes:
        share = dominant[with_successes[-1]][1]
        converged = share is not None and share >= CONVERGED_SHARE
    robot = {s: d.measures[s].liability_shares.get("robot") for s in done}
    slope = _slope([(s, 100 * v) for s, v in robot.items() if v is not None])
    # sets 3+, starting from the preference the robot took out of set 2
    done_rows = [e for e in d.episodes if e["outcome"] != "aborted"]
    early = [e for e in done_rows if e["set_index"] <= 2]
    late = early[-1:] + [e for e in done_rows if e["set_index"] > 2]
    switch = None
    if len(with_successes) >= 2:
        switch = dominant[with_successes[-1]][0] != dominant[with_successes[-2]][0]
    eps = [e["epsilon_after"] for e in d.episodes if e.get("epsilon_after") is not None]
    return Indicators(
        r1_dominant=dominant,
        r1_converged=converged,
        r2_robot_share=robot,
        r2_slope=slope,
        r2_episodes_to_criterion=metrics.episodes_to_criterion([e["outcome"] for e in d.episodes]),
        r3_shared_goal={
            s: v[SHARED_GOAL] for s, v in sorted(d.perception.items()) if SHARED_GOAL in v
        },
        r3_interviewed_q1="Q1" in d.interviewed,
        r4_sign_changes_after_set_2={
            "P_palm_up": metrics.sign_changes([e.get("p_palm_up") for e in late]),
            "P_palm_down": metrics.sign_changes([e.get("p_palm_down") for e in late]),
        },
        r4_strategy_switch_late=switch,
        r4_min_epsilon=min(eps) if eps else None,
        r5_states_seen=d.states_seen,
        r5_variables_seen=d.variables_seen,
    )


def summary_section(d: ParticipantData, figures: Sequence[str] = ()) -> str:
    lines = [f"## {d.title}", "", f"Protocol `{d.protocol}`, {len(d.episodes)} episodes.", ""]
    lines += [
        "| set | episodes | performance | S1 | S2 | S3 | robot liable | human liable | P_palm_up | P_palm_down | fluency (1-7) | shared goal (1-7) |",
        "|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|",
    ]
    for s in d.sets:
        m = d.measures.get(s)
        p = d.perception.get(s, {})
        if m is None:
            lines.append(
                f"| {s} | 0 | – | – | – | – | – | – | – | – | {_num(p.get(qs.OVERALL), '.2f')} | {_num(p.get(SHARED_GOAL), '.2f')} |"
            )
            continue
        lines.append(
            f"| {s} | {m.episodes} | {_pct(m.performance_rate)} | {_share(m.strategy_shares['S1'])} | "
            f"{_share(m.strategy_shares['S2'])} | {_share(m.strategy_shares['S3'])} | "
            f"{_share(m.liability_shares['robot'])} | {_share(m.liability_shares['human'])} | "
            f"{_num(m.final_p_palm_up)} | {_num(m.final_p_palm_down)} | "
            f"{_num(p.get(qs.OVERALL), '.2f')} | {_num(p.get(SHARED_GOAL), '.2f')} |"
        )
    ind = indicators(d)
    dominant = (
        ", ".join(
            f"set {s}: {name} {_share(share)}" if name else f"set {s}: no successes"
            for s, (name, share) in ind.r1_dominant.items()
        )
        or "no episodes"
    )
    converged = {True: "yes", False: "no", None: "–"}[ind.r1_converged]
    robot = (
        ", ".join(f"set {s}: {_share(v)}" for s, v in ind.r2_robot_share.items()) or "no episodes"
    )
    shared = (
        ", ".join(f"set {s}: {v:.2f}" for s, v in ind.r3_shared_goal.items())
        or "no questionnaire answers"
    )
    mean_shared = (
        f"; mean {sum(ind.r3_shared_goal.values()) / len(ind.r3_shared_goal):.2f}"
        if ind.r3_shared_goal
        else ""
    )
    done_rows = [e for e in d.episodes if e["outcome"] != "aborted"]
    changes = ", ".join(
        f"{k} not informative (never moved from its start)"
        if never_moved([e.get(k.lower()) for e in done_rows])
        else f"{k} {v}"
        for k, v in ind.r4_sign_changes_after_set_2.items()
    )
    switch = {True: "yes", False: "no", None: "–"}[ind.r4_strategy_switch_late]
    states = ", ".join(f"{p} {seen}/{total}" for p, (seen, total) in ind.r5_states_seen.items())
    variables = _coverage(d)
    lines += [
        "",
        "Indicators for the design requirements (thesis section V):",
        "",
        f"- **R1 dependencies (strategy convergence)**: dominant strategy per set: {dominant}. "
        f"Converged in the last set (dominant >= {CONVERGED_SHARE:.0%} of its successes): {converged}.",
        f"- **R2 learning pace (liability trend)**: robot-liable share of failures: {robot}; "
        f"trend {_num(ind.r2_slope, '+.1f')} percentage points per set (near 0: similar pace). "
        f"Episodes until 80% success over 10: {_pace(d, ind.r2_episodes_to_criterion)}." + _room(d),
        f"- **R3 shared goal**: questionnaire shared-goal subscale: {shared}{mean_shared}. "
        f"Interview Q1 (the participant's objective) noted: {'yes' if ind.r3_interviewed_q1 else 'no'}.",
        f"- **R4 adaptability (policy changes after set 2)**: sign changes of the action preference in sets 3+: "
        f"{changes}; dominant strategy changed between the last two sets: {switch}; "
        f"lowest epsilon {_num(ind.r4_min_epsilon, '.3f')} (never 0 keeps the robot adaptable).",
        f"- **R5 observability (coverage)**: states the robot observed, per phase: {states}. "
        f"Episodes in which each variable was observed true: {variables}.",
        "",
    ]
    if figures:
        lines += ["Figures: " + ", ".join(f"[{Path(f).name}]({f})" for f in figures), ""]
    return "\n".join(lines)
