"""Censored episodes-to-criterion (core/survival.py): a hand-worked Kaplan-Meier example and
statsmodels' SurvfuncRight as the reference."""

from __future__ import annotations

import numpy as np
import pytest

from colearn_cli.core.survival import censored_times, kaplan_meier, km_median, restricted_mean

# six runs: reached at 3, 5 and 8 episodes; one censored at 5 (ran 5 episodes), two at 10, 12
TIMES = [3, 5, 5, 8, 10, 12]
REACHED = [True, True, False, True, False, False]


def test_the_hand_worked_example():
    """At 3: 6 at risk, 1 reaches, S = 5/6. At 5: 5 at risk (the run censored at 5 still is),
    1 reaches, S = 5/6 * 4/5 = 2/3. At 8: 3 at risk, S = 2/3 * 2/3 = 4/9 <= 1/2: the median
    is 8. The area up to 12: 3 * 1 + 2 * 5/6 + 3 * 2/3 + 4 * 4/9 = 76/9."""
    km = kaplan_meier(TIMES, REACHED)
    assert [t for t, _ in km] == [3, 5, 8]
    assert [s for _, s in km] == pytest.approx([5 / 6, 2 / 3, 4 / 9])
    assert km_median(TIMES, REACHED) == 8
    assert restricted_mean(TIMES, REACHED) == pytest.approx(76 / 9)
    c = censored_times(TIMES, REACHED)
    assert (c.runs, c.reached, c.censored, c.tau) == (6, 3, 3, 12)
    assert "median 8 episodes" in c.text() and "3 of 6 censored" in c.text()
    # dropping the censored runs, as a plain mean of the reached ones does, gives 16/3 = 5.3
    assert c.restricted_mean > sum([3, 5, 8]) / 3


def test_more_than_half_never_reaching_it_has_no_median():
    c = censored_times([10, 20, 20, 20], [True, False, False, False])
    assert c.median is None and "median not reached" in c.text()
    assert c.restricted_mean == pytest.approx(10 + 0.75 * 10)


def test_against_statsmodels_survfuncright():
    from statsmodels.duration.survfunc import SurvfuncRight

    rng = np.random.default_rng(7)
    for _ in range(20):
        n = int(rng.integers(5, 40))
        t = rng.integers(10, 90, n).astype(float)
        e = rng.random(n) < 0.6
        if not e.any():
            continue
        ref = SurvfuncRight(t, e.astype(int))
        mine = kaplan_meier(t, e)
        assert [x for x, _ in mine] == pytest.approx(list(ref.surv_times))
        assert [s for _, s in mine] == pytest.approx(list(ref.surv_prob))
        # statsmodels takes the first time with S < 0.5 (SAS); with S never exactly 0.5 the two
        # definitions agree
        if not np.any(np.isclose(ref.surv_prob, 0.5)):
            q = ref.quantile(0.5)
            assert km_median(t, e) == (None if np.isnan(q) else pytest.approx(q))
        # the restricted mean is the area under statsmodels' step function up to the longest run
        tau = t.max()
        edges = np.concatenate([[0.0], ref.surv_times, [tau]])
        heights = np.concatenate([[1.0], ref.surv_prob])
        area = float(np.sum(heights * np.diff(edges)))
        assert restricted_mean(t, e) == pytest.approx(area)
