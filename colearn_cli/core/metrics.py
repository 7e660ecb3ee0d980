"""The study's measures (docs/method.md section 7), per set and per participant, from episode rows.

Rows are mappings with at least: participant_id, set_index, episode, outcome, strategy,
liability, and optionally liability_override, p_palm_up, p_palm_down, score. Aborted episodes
count in no rate: they are neither successes nor failures.
"""

from __future__ import annotations

from collections.abc import Iterable, Mapping, Sequence
from dataclasses import dataclass, field
from typing import Any

STRATEGY_NAMES = ("S1", "S2", "S3")
PARTIES = ("robot", "human")


@dataclass(frozen=True)
class Measures:
    participant_id: str
    set_index: int | None  # None: the whole participant
    episodes: int  # not aborted
    successes: int
    failures: int
    aborted: int
    performance_rate: float | None  # successes / episodes x 100
    strategies: dict[str, int] = field(default_factory=dict)
    strategy_shares: dict[str, float | None] = field(default_factory=dict)  # among successes
    liability: dict[str, int] = field(default_factory=dict)
    liability_shares: dict[str, float | None] = field(default_factory=dict)  # among failures
    final_p_palm_up: float | None = None
    final_p_palm_down: float | None = None
    mean_score: float | None = None


def effective_liability(row: Mapping[str, Any]) -> str | None:
    """The experimenter's override if there is one, else the automatic label."""
    return row.get("liability_override") or row.get("liability")


def measures(
    rows: Sequence[Mapping[str, Any]], participant_id: str, set_index: int | None
) -> Measures:
    done = [r for r in rows if r["outcome"] != "aborted"]
    succ = [r for r in done if r["outcome"] == "success"]
    fail = [r for r in done if r["outcome"] == "failure"]
    strategies = {s: sum(1 for r in succ if r.get("strategy") == s) for s in STRATEGY_NAMES}
    liab = {p: sum(1 for r in fail if effective_liability(r) == p) for p in PARTIES}
    last = rows[-1] if rows else {}
    scores = [r["score"] for r in done if r.get("score") is not None]
    return Measures(
        participant_id=participant_id,
        set_index=set_index,
        episodes=len(done),
        successes=len(succ),
        failures=len(fail),
        aborted=len(rows) - len(done),
        performance_rate=100.0 * len(succ) / len(done) if done else None,
        strategies=strategies,
        strategy_shares={s: (n / len(succ) if succ else None) for s, n in strategies.items()},
        liability=liab,
        liability_shares={p: (n / len(fail) if fail else None) for p, n in liab.items()},
        final_p_palm_up=last.get("p_palm_up"),
        final_p_palm_down=last.get("p_palm_down"),
        mean_score=sum(scores) / len(scores) if scores else None,
    )


def _grouped(rows: Iterable[Mapping[str, Any]]) -> dict[str, list[Mapping[str, Any]]]:
    out: dict[str, list[Mapping[str, Any]]] = {}
    for r in rows:
        out.setdefault(r["participant_id"], []).append(r)
    for lst in out.values():
        lst.sort(key=lambda r: r["episode"])
    return out


def per_set(rows: Iterable[Mapping[str, Any]]) -> list[Measures]:
    """Measures for every participant and set, in order."""
    out = []
    for pid, lst in _grouped(rows).items():
        sets = sorted({r["set_index"] for r in lst})
        for s in sets:
            out.append(measures([r for r in lst if r["set_index"] == s], pid, s))
    return out


def per_participant(rows: Iterable[Mapping[str, Any]]) -> list[Measures]:
    return [measures(lst, pid, None) for pid, lst in _grouped(rows).items()]


def preference_series(
    rows: Sequence[Mapping[str, Any]],
) -> list[tuple[int, int, float | None, float | None]]:
    """(episode, set, P_palm_up, P_palm_down) after every episode of one participant."""
    return [(r["episode"], r["set_index"], r.get("p_palm_up"), r.get("p_palm_down")) for r in rows]


def sign_changes(values: Sequence[float | None]) -> int:
    """How often a preference changes sign (zero is no side), e.g. drop <-> serve (R4)."""
    signs = [1 if v > 0 else -1 for v in values if v is not None and v != 0]
    return sum(1 for a, b in zip(signs, signs[1:]) if a != b)


def moving_success_rate(outcomes: Sequence[str], window: int) -> list[float]:
    """Success share over the last `window` non-aborted episodes, after each of them."""
    done = [o == "success" for o in outcomes if o != "aborted"]
    out, acc = [], 0
    for i, s in enumerate(done):
        acc += s
        if i >= window:
            acc -= done[i - window]
        out.append(acc / min(i + 1, window))
    return out


def episodes_to_criterion(
    outcomes: Sequence[str], window: int = 10, criterion: float = 0.8
) -> int | None:
    """Learning pace (R2): the episode (1-based, among non-aborted) at which the moving-window
    success rate first reaches the criterion over a full window; None if never."""
    rates = moving_success_rate(outcomes, window)
    for i, r in enumerate(rates):
        if i + 1 >= window and r >= criterion:
            return i + 1
    return None
