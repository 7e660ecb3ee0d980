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


@pytest.mark.parametrize("bit_generator", [np.random.PCG64, np.random.MT19937, np.random.Philox])
def test_integers_is_numpys_between_other_draws(bit_generator) -> None:
    # integers(n) uses the bit generator's 32-bit draws, which PCG64 takes two from one 64-bit
    # output (the other half waits in its state); random() and standard_normal() take 64 bits
    # and leave that half alone. Mixed as a learner and a human mix them, the values and the
    # state (which a checkpoint saves) stay numpy's, for ranges up to 2**32 and beyond
    src = np.random.default_rng(17)
    a, b = np.random.Generator(bit_generator(5)), np.random.Generator(bit_generator(5))
    sizes = [1, 2, 3, 5, 7, 1000, (1 << 31) + 7, (1 << 32) - 1, 1 << 32, (1 << 32) + 3, 1 << 40]
    for _ in range(20_000):
        op = src.random()
        if op < 0.5:
            n = sizes[int(src.integers(len(sizes)))]
            assert draws.integers(b, n) == int(a.integers(n))
        elif op < 0.75:
            assert b.random() == a.random()
        else:
            assert b.standard_normal() == a.standard_normal()
    # the same state: the same 32-bit and 64-bit draws from here on
    assert [draws.integers(b, 9) for _ in range(9)] == [int(a.integers(9)) for _ in range(9)]
    assert b.random(8).tolist() == a.random(8).tolist()
    if bit_generator is np.random.PCG64:
        assert a.bit_generator.state == b.bit_generator.state


def test_integers_after_a_restored_state_goes_on_as_numpy() -> None:
    # a checkpoint's restore rewrites the bit generator's state in place, the buffered half too
    a, b = np.random.default_rng(8), np.random.default_rng(9)
    int(a.integers(3))  # a's state now holds a buffered 32-bit half
    b.bit_generator.state = a.bit_generator.state
    assert [draws.integers(b, 3) for _ in range(50)] == [int(a.integers(3)) for _ in range(50)]
