"""The per-run measures and the report's statistics, on hand-made episode sequences."""

from __future__ import annotations

import math

import pytest

from colearn_cli.sweeps.measures import (
    WINDOW,
    readaptation,
    run_measures,
    switch_episode,
    switch_uptake,
)
from colearn_cli.sweeps.report import hedges_g, mean_ci, t_quantile


def rows(outcomes: str, sets: int = 2, strategy: str = "S1", liability: str = "robot"):
    """One row per character: s = success, f = failure; split evenly into sets."""
    per = math.ceil(len(outcomes) / sets)
    return [
        {
            "episode": i + 1,
            "set_index": i // per + 1,
            "outcome": "success" if c == "s" else "failure",
            "strategy": strategy if c == "s" else None,
            "liability": None if c == "s" else liability,
            "p_palm_up": 1.0,
            "p_palm_down": -1.0,
        }
        for i, c in enumerate(outcomes)
    ]


def test_learning_pace_is_the_episode_the_window_first_reaches_the_criterion():
    m = run_measures(rows("ffff" + "s" * 12), "trainer")
    # windows of 10 ending at episodes 10..: episode 12 holds 8 successes of 10 for the first time
    assert m["learning_pace"] == 12
    assert run_measures(rows("sf" * 20), "trainer")["learning_pace"] is None  # 50 %: never


def test_the_switcher_switches_at_the_start_of_set_four_and_only_it():
    from colearn_cli.core.humans import SET4

    assert switch_episode("switcher") == SET4 + 1
    assert switch_episode("trainer") is None


def test_readaptation_counts_post_switch_episodes_until_the_rate_recovers():
    before = "s" * 30
    # five failures after the switch: the window of post-switch episodes 4..13 holds 8 of 10
    assert readaptation([_o(c) for c in before + "fffff" + "s" * 20], 31) == 13
    assert readaptation([_o(c) for c in before + "s" * 20], 31) == WINDOW  # no dip: one full window
    assert readaptation([_o(c) for c in before + "f" * 20], 31) is None  # never recovers
    assert readaptation([_o(c) for c in "s" * 20], 31) is None  # never reaches the switch


def _o(c: str) -> str:
    return "success" if c == "s" else "failure"


def test_strategy_convergence_and_liability_balance():
    r = rows("ssff" * 4, sets=2)
    for x in r[8:]:
        if x["outcome"] == "success":
            x["strategy"] = "S2" if x["episode"] % 2 else "S1"
        else:
            x["liability"] = "human"
    m = run_measures(r, "trainer")
    assert m["final_performance"] == 50.0
    assert m["dominant_strategy_share"] == 0.5 and m["strategy_entropy"] == pytest.approx(1.0)
    assert m["robot_liability_share"] == 0.5
    assert m["liability_trend"] == pytest.approx(-1.0)  # set 1 all robot, set 2 all human
    assert m["ps_sign_changes"] == 0


def test_t_quantiles_match_the_tables():
    for df, q in ((1, 12.7062), (2, 4.3027), (5, 2.5706), (10, 2.2281), (30, 2.0423)):
        assert t_quantile(0.975, df) == pytest.approx(q, abs=1e-4)


def test_mean_ci_and_hedges_g():
    mean, sd, lo, hi = mean_ci([1.0, 2.0, 3.0])
    assert (mean, sd) == (2.0, 1.0) and hi - mean == pytest.approx(4.3027 / math.sqrt(3), abs=1e-4)
    d, g, glo, ghi = hedges_g([1, 2, 3, 4], [2, 3, 4, 5])
    assert d == pytest.approx(1 / math.sqrt(5 / 3)) and g == pytest.approx(d * (1 - 3 / 23))
    assert glo < g < ghi
    assert hedges_g([1, 1], [1, 1])[1] == 0.0 and hedges_g([1], [2, 3]) == (None, None, None, None)


def test_switch_uptake_counts_post_switch_episodes_until_s2_is_the_majority():
    r = rows("s" * 60, sets=4)
    for x in r[30 + 12 :]:
        x["strategy"] = "S2"  # from post-switch episode 13 on the handovers are pulled
    # the window of post-switch episodes 8..17 holds 5 x S1 and 5 x S2: not yet a majority; 9..18 is
    assert switch_uptake(r, 31) == 18
    assert switch_uptake(rows("s" * 60), 31) is None
    assert switch_uptake(r, None) is None


def test_sweep_effects_pair_the_runs_of_one_seed_like_rs_paired_t_test():
    from colearn_cli.sweeps.report import paired_effect

    # R's sleep data as ten seeds of two variants (t.test(..., paired = TRUE): p = 0.002833,
    # 95 % CI of the mean difference -2.4598858 .. -0.7001142)
    a = dict(enumerate([1.9, 0.8, 1.1, 0.1, -0.1, 4.4, 5.5, 1.6, 4.6, 3.4]))
    b = dict(enumerate([0.7, -1.6, -0.2, -1.2, -0.1, 3.4, 3.7, 0.8, 0.0, 2.0]))
    b[99] = 50.0  # a seed only one variant has is no pair
    n, mean, lo, hi, p, dz = paired_effect(a, b)
    assert n == 10 and mean == pytest.approx(-1.58)
    assert (lo, hi) == pytest.approx((-2.4598858, -0.7001142), abs=1e-7)
    assert p == pytest.approx(0.002833, abs=1e-6)
    assert dz == pytest.approx(-1.58 / 1.2299955, abs=1e-6)
