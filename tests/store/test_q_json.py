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
