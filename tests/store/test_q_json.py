"""The stored Q-table text is json.dumps of the values rounded to 12 places, byte for byte."""

from __future__ import annotations

import json
import math

import numpy as np

from colearn_cli.store.store import q_json


def reference(q) -> str:
    return json.dumps([round(float(x), 12) for x in q])


def test_the_q_text_is_json_of_the_rounded_values_whatever_the_values():
    rng = np.random.default_rng(0)
    tables = [rng.normal(0, 10, 27).tolist() for _ in range(200)]
    tables += [
        [0.0, -0.0, 1e-13, -1e-13, 5e-13, 0.1 + 0.2, 123456789.123456789, -7.25, 1e300],
        [math.nan, 1.0],
        [math.inf, -math.inf, 2.0],
        list(np.array([0.5, -0.0, 3.0])),  # numpy scalars, as a numpy table gives them
        [],
    ]
    for q in tables + tables:  # twice: the second time from the remembered texts
        assert q_json(q) == reference(q)


def test_the_remembered_texts_stay_few_over_many_episodes():
    # a sweep's writer (or a worker) writes millions of Q-values: only the last episode's texts
    # are worth keeping, and the texts are the same with the store cleared in between
    from colearn_cli.store import rows

    rng = np.random.default_rng(1)
    q = rng.normal(0, 10, 27)
    for _ in range(2_000):  # five entries change an episode, as a trace of five steps does
        q[rng.integers(0, 27, 5)] += rng.normal(0, 1, 5)
        assert q_json(q.tolist()) == reference(q)
        assert len(rows._Q_TEXT) <= rows._Q_TEXT_MAX
