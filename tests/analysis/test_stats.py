"""Within-subject statistics against published reference values and hand-worked numbers."""

from __future__ import annotations

import numpy as np
import pytest

from colearn_cli.analysis.stats import (
    Observation,
    friedman,
    mixed_model,
    paired_difference,
    paired_differences,
    participant_means,
)
from colearn_cli.core.design import balanced_latin_square

# R's datasets::sleep (Cushny & Peebles 1905): extra hours of sleep under two drugs, the same
# ten patients. R documents `t.test(extra ~ group, data = sleep, paired = TRUE)`:
# t = -4.0621, df = 9, p-value = 0.002833, 95 % CI -2.4598858 -0.7001142, mean diff -1.58.
SLEEP_1 = [0.7, -1.6, -0.2, -1.2, -0.1, 3.4, 3.7, 0.8, 0.0, 2.0]
SLEEP_2 = [1.9, 0.8, 1.1, 0.1, -0.1, 4.4, 5.5, 1.6, 4.6, 3.4]

# R's friedman.test example (Hollander & Wolfe 1973, p. 140): rounding first base, three
# methods, 22 players. R documents Friedman chi-squared = 11.143, df = 2, p-value = 0.003805.
ROUNDING_TIMES = [
    (5.40, 5.50, 5.55),
    (5.85, 5.70, 5.75),
    (5.20, 5.60, 5.50),
    (5.55, 5.50, 5.40),
    (5.90, 5.85, 5.70),
    (5.45, 5.55, 5.60),
    (5.40, 5.40, 5.35),
    (5.45, 5.50, 5.35),
    (5.25, 5.15, 5.00),
    (5.85, 5.80, 5.70),
    (5.25, 5.20, 5.10),
    (5.65, 5.55, 5.45),
    (5.60, 5.35, 5.45),
    (5.05, 5.00, 4.95),
    (5.50, 5.50, 5.40),
    (5.45, 5.55, 5.50),
    (5.55, 5.55, 5.35),
    (5.45, 5.50, 5.55),
    (5.50, 5.45, 5.25),
    (5.65, 5.60, 5.40),
    (5.70, 5.65, 5.55),
    (6.30, 6.30, 6.25),
]


def test_paired_difference_reproduces_rs_sleep_example():
    d = paired_difference("drug 2", "drug 1", SLEEP_2, SLEEP_1)
    assert d.n == 10 and d.mean == pytest.approx(-1.58)
    assert d.t == pytest.approx(-4.0621, abs=1e-4)
    assert d.p == pytest.approx(0.002833, abs=1e-6)
    assert (d.ci_low, d.ci_high) == pytest.approx((-2.4598858, -0.7001142), abs=1e-7)
    assert d.dz == pytest.approx(-1.58 / 1.2299955, abs=1e-6)


def test_paired_differences_work_on_participant_means_of_long_data():
    obs = [Observation(f"p{i}", "one", 1, v) for i, v in enumerate(SLEEP_1)]
    obs += [Observation(f"p{i}", "two", 2, v) for i, v in enumerate(SLEEP_2)]
    # a second block of condition "two" at the same value leaves the means unchanged
    obs += [Observation(f"p{i}", "two", 3, v) for i, v in enumerate(SLEEP_2)]
    (d,) = paired_differences(obs, ["one", "two"])
    assert (d.a, d.b, d.mean) == ("one", "two", pytest.approx(1.58))
    assert d.p == pytest.approx(0.002833, abs=1e-6)
    assert participant_means(obs)["p0"] == {"one": 0.7, "two": 1.9}


def test_identical_differences_have_no_error_and_a_certain_verdict():
    d = paired_difference("a", "b", [1.0, 2.0, 3.0], [2.0, 3.0, 4.0])
    assert (d.mean, d.sd, d.p, d.ci_low, d.ci_high) == (1.0, 0.0, 0.0, 1.0, 1.0)
    same = paired_difference("a", "b", [1.0, 2.0], [1.0, 2.0])
    assert same.p == 1.0 and same.t == 0.0


def test_friedman_reproduces_rs_rounding_times_example():
    obs = [
        Observation(f"player{i}", m, k + 1, v)
        for i, row in enumerate(ROUNDING_TIMES)
        for k, (m, v) in enumerate(zip(("round out", "narrow angle", "wide angle"), row))
    ]
    res = friedman(obs, ["round out", "narrow angle", "wide angle"])
    assert res is not None and (res.n, res.k) == (22, 3)
    assert res.statistic == pytest.approx(11.143, abs=1e-3)
    assert res.p == pytest.approx(0.003805, abs=1e-6)
    assert friedman(obs, ["round out", "narrow angle"]) is None  # two conditions: paired test


def latin_square_data(n_participants: int, effects: dict[str, float], order_slope: float, seed=0):
    rng = np.random.default_rng(seed)
    names = list(effects)
    rows = balanced_latin_square(len(names))
    obs = []
    for p in range(n_participants):
        person = rng.normal(0, 3.0)
        for pos, ci in enumerate(rows[p % len(rows)], start=1):
            c = names[ci]
            value = 50 + person + effects[c] + order_slope * pos + rng.normal(0, 1.0)
            obs.append(Observation(f"p{p}", c, pos, value))
    return obs


def test_mixed_model_estimates_equal_the_within_participant_least_squares_of_a_balanced_square():
    effects = {"leader": 0.0, "follower": 4.0, "patient": -3.0, "impatient": 1.0}
    obs = latin_square_data(16, effects, order_slope=2.0)
    res = mixed_model(obs, list(effects))
    assert res is not None and res.converged and res.n_participants == 16 and res.n_obs == 64
    # the same fixed effects by hand: least squares with one intercept per participant (a
    # balanced Latin square carries no condition or position information between participants)
    people = sorted({o.participant for o in obs})
    X, y = [], []
    for o in obs:
        row = [1.0 if o.participant == p else 0.0 for p in people]
        row += [1.0 if o.condition == c else 0.0 for c in ("follower", "patient", "impatient")]
        X.append(row + [float(o.position)])
        y.append(o.value)
    beta = np.linalg.lstsq(np.array(X), np.array(y), rcond=None)[0][len(people) :]
    for name, b in zip(("follower", "patient", "impatient", "position"), beta):
        assert res.term(name).estimate == pytest.approx(b, abs=1e-4)
    # and near the generating values, with intervals that cover them
    for name, true in (("follower", 4.0), ("patient", -3.0), ("impatient", 1.0), ("position", 2.0)):
        t = res.term(name)
        assert t.ci_low < true < t.ci_high
    assert res.term("position").p < 0.001  # the order effect is visible
    assert res.participant_variance > res.residual_variance  # people differ more than blocks


def test_mixed_model_needs_three_participants():
    obs = latin_square_data(2, {"a": 0.0, "b": 1.0}, 0.0)
    assert mixed_model(obs, ["a", "b"]) is None


def test_a_singular_mixed_fit_says_which_terms_have_no_standard_error():
    """Seven observations of four participants from a simulated two-condition cohort (one
    participant ran one block): statsmodels' REML fit is singular, the condition's and the
    position's standard errors are NaN. That was a RuntimeWarning on the screen and an empty
    CI in the summary with only 'did not converge'; now no warning, and the summary names the
    terms without a standard error and points to the paired differences."""
    import warnings

    from colearn_cli.analysis.conditions import mixed_lines
    from colearn_cli.analysis.stats import Observation, mixed_model

    rows = [
        ("1", "open", 1, 1.0),
        ("1", "closed", 2, 1.0),
        ("2", "closed", 1, 0.5),
        ("3", "open", 1, 0.5),
        ("3", "closed", 2, 1.0),
        ("4", "closed", 1, 1.0),
        ("4", "open", 2, 1.0),
    ]
    obs = [Observation(f"sim-two-1-00{p}", c, pos, v) for p, c, pos, v in rows]
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        mm = mixed_model(obs, ["open", "closed"])
    assert mm is not None and (mm.n_obs, mm.n_participants) == (7, 4)
    assert mm.term("closed").se != mm.term("closed").se  # NaN
    assert mm.term("Intercept").se == pytest.approx(0.259, abs=0.01)
    text = "\n".join(mixed_lines(mm))
    assert "| closed | 0.02 | [-, -] | - |" in text
    assert "no standard error for closed, position: the fit is singular" in text
    assert "read the paired differences" in text
