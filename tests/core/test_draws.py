"""core/draws.py gives numpy's own values from the same stream (numpy is the reference)."""

from __future__ import annotations

import numpy as np
import pytest

from colearn_cli.core import draws


def _softmax(values: np.ndarray, temperature: float) -> np.ndarray:
    w = np.exp((values - values.max()) / temperature)
    return w / w.sum()


@pytest.mark.parametrize("seed", range(4))
def test_choice_is_numpys_choice(seed: int) -> None:
    src = np.random.default_rng(seed)
    for _ in range(500):
        n = int(src.integers(1, 8))
        values = np.round(src.normal(0.0, 8.0, size=n), int(src.integers(0, 3)))
        if src.random() < 0.2:
            values[:] = values[0]  # ties: equal weights
        p = _softmax(values, float(src.uniform(0.3, 4.0)))
        s = int(src.integers(1 << 40))
        a, b = np.random.default_rng(s), np.random.default_rng(s)
        for _ in range(4):
            assert draws.choice(b, p) == int(a.choice(n, p=p))
        assert a.random() == b.random()  # the same number of bits consumed


def test_choice_with_impossible_arms() -> None:
    p = np.array([0.0, 0.5, 0.0, 0.5, 0.0])
    a, b = np.random.default_rng(3), np.random.default_rng(3)
    got = [draws.choice(b, p) for _ in range(2000)]
    assert got == [int(a.choice(5, p=p)) for _ in range(2000)]
    assert set(got) == {1, 3}


@pytest.mark.parametrize("seed", range(3))
def test_uniform_and_normal_are_numpys(seed: int) -> None:
    src = np.random.default_rng(100 + seed)
    a, b = np.random.default_rng(seed), np.random.default_rng(seed)
    for _ in range(3000):
        lo = float(src.uniform(-10.0, 10.0))
        hi = lo + float(src.uniform(0.0, 20.0))
        assert draws.uniform(b, lo, hi) == float(a.uniform(lo, hi))
        mean, sd = float(src.normal(0.0, 3.0)), float(src.uniform(0.0, 2.0))
        assert draws.normal(b, mean, sd) == float(a.normal(mean, sd))
    assert a.random() == b.random()


@pytest.mark.parametrize("n", [1, 2, 3, 4, 6, 9])
def test_softmax_choice_is_numpys(n: int) -> None:
    src = np.random.default_rng(n)
    for _ in range(400):
        values = np.round(src.normal(0.0, 10.0, size=n), int(src.integers(0, 4)))
        temperature = float(src.uniform(0.5, 4.0))
        s = int(src.integers(1 << 40))
        a, b = np.random.default_rng(s), np.random.default_rng(s)
        for _ in range(3):
            want = int(a.choice(n, p=_softmax(values, temperature)))
            assert draws.softmax_choice(b, values.tolist(), temperature) == want
