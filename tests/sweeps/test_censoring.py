"""The sweep report keeps the runs that never reached the learning criterion (Kaplan-Meier,
censored at their length) and flags a measure at its floor or ceiling."""

from __future__ import annotations

import pytest

from colearn_cli.cli.sweep import _cell, room_warnings
from colearn_cli.sweeps.measures import MEASURES, run_measures
from colearn_cli.sweeps.report import SweepRuns, summarize

# the hand-worked example of tests/core/test_survival.py: reached at 3, 5, 8; never reached in
# runs of 5, 10 and 12 episodes
PACE = [(3, 20), (5, 20), (None, 5), (8, 20), (None, 10), (None, 12)]


def _runs(profile: str, first: float) -> list[dict]:
    runs = []
    for k, (pace, episodes) in enumerate(PACE):
        m: dict[str, float | None] = dict.fromkeys(MEASURES)
        m.update(
            learning_pace=pace, episodes=episodes, first_performance=first, final_performance=first
        )
        runs.append(
            {
                "participant_id": f"{profile}-{k}",
                "variant": "base",
                "profile": profile,
                "seed": k,
                "measures": m,
            }
        )
    return runs


def test_learning_pace_counts_every_run_censored_ones_at_their_length():
    sweep = SweepRuns("t", ["base"], ["trainer"], None, 6, _runs("trainer", 50.0))
    s = {x.measure: x for x in summarize(sweep)}
    pace = s["learning_pace"]
    assert pace.mean == pytest.approx(16 / 3) and pace.n == 3  # the reached runs only
    assert (pace.censored, pace.km_median, pace.km_tau) == (3, 8, 12)
    assert pace.km_restricted_mean == pytest.approx(76 / 9)
    assert _cell(pace) == "8 / 8.44 c=3"
    # the trainer never switches strategy: readaptation is not censored, it cannot happen
    assert s["readaptation"].censored is None and _cell(s["readaptation"]) == "-"
    assert s["first_performance"].bound is None and not room_warnings(summarize(sweep))


def test_a_set_1_performance_at_the_ceiling_is_flagged_with_what_it_hides():
    sweep = SweepRuns("t", ["base"], ["taker"], None, 6, _runs("taker", 97.0))
    summary = summarize(sweep)
    first = next(x for x in summary if x.measure == "first_performance")
    assert first.bound == "ceiling" and _cell(first).endswith("[ceiling]")
    assert room_warnings(summary) == [
        "base / taker: set 1 performance 97 % is at the ceiling: learning pace and final "
        "performance cannot show learning there"
    ]
    low = SweepRuns("t", ["base"], ["taker"], None, 6, _runs("taker", 4.0))
    assert next(x for x in summarize(low) if x.measure == "first_performance").bound == "floor"


def test_first_performance_is_set_1s_success_share_of_the_episodes_not_aborted():
    rows = [
        {"episode": 1, "set_index": 1, "outcome": "success"},
        {"episode": 2, "set_index": 1, "outcome": "aborted"},
        {"episode": 3, "set_index": 1, "outcome": "failure"},
        {"episode": 4, "set_index": 2, "outcome": "success"},
    ]
    assert run_measures(rows, "trainer")["first_performance"] == 50.0
