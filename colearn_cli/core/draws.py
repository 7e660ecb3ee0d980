"""numpy Generator draws, value for value, without numpy's per-call overhead.

`Generator.choice(n, p=p)`, `.uniform(lo, hi)`, `.normal(mean, sd)` and `.integers(n)` for
one value each cost 1-35 microseconds in argument checks and array wrapping; a simulated
episode draws several. These functions consume the same bits of the same stream and do the
same arithmetic (numpy's own: the cumulative sum in order, divided by its last entry, a
right-sided search of one `random()`; `lo + (hi - lo) * random()`; `mean + sd *
standard_normal()`; Lemire's bounded integer on the bit generator's own 32-bit draws), so a
seed gives the same values: tests/core/test_draws.py holds them to numpy's on many parameters.

`stream(rng)` is what the event world and the learner draw single values from: the generator
itself, or, where the optional compiled build runs (this module compiled, colearn_cli/
compiled.py), a `core/_streams.c` Stream on the same bit generator, whose random(),
standard_normal() and exponential(scale) call numpy's own C functions directly (some 40 ns
instead of about 1 us): the same values and the same state afterwards.
"""

from __future__ import annotations

import importlib.machinery
import math
import sys
from bisect import bisect_right
from typing import Any

import numpy as np


def choice(rng: np.random.Generator, p: np.ndarray) -> int:
    """`int(rng.choice(len(p), p=p))` for valid probabilities `p` (1-D, summing to 1)."""
    cdf = []
    acc = 0.0
    for x in p.tolist():
        acc += x
        cdf.append(acc)
    last = cdf[-1]
    return bisect_right([c / last for c in cdf], rng.random())


def softmax_choice(rng: np.random.Generator, values: list[float], temperature: float) -> int:
    """`choice(rng, w / w.sum())` with `w = np.exp((v - v.max()) / temperature)`.

    numpy sums fewer than 8 numbers in order, as this does (more: pairwise, so those go through
    numpy); its float64 exp is the C library's on builds without AVX-512, as here. Where a
    build's exp differs in the last bit, a draw differs only when `random()` falls within
    that bit of a boundary between two arms.
    """
    if len(values) >= 8:
        v = np.asarray(values, dtype=float)
        w = np.exp((v - v.max()) / temperature)
        return choice(rng, w / w.sum())
    top = max(values)
    w = [math.exp((x - top) / temperature) for x in values]
    total = 0.0
    for x in w:
        total += x
    cdf = []
    acc = 0.0
    for x in w:
        acc += x / total
        cdf.append(acc)
    last = cdf[-1]
    return bisect_right([c / last for c in cdf], rng.random())


def uniform(rng: np.random.Generator, lo: float, hi: float) -> float:
    """`float(rng.uniform(lo, hi))`."""
    return lo + (hi - lo) * rng.random()


def normal(rng: np.random.Generator, mean: float, sd: float) -> float:
    """`float(rng.normal(mean, sd))`."""
    return mean + sd * rng.standard_normal()


def integers(rng: np.random.Generator, n: int) -> int:
    """`int(rng.integers(n))` for 1 <= n <= 2**32: numpy's Lemire method for ranges that fit
    in 32 bits (numpy/random/src/distributions/distributions.c,
    buffered_bounded_lemire_uint32) on the bit generator's own next_uint32, so its 32-bit
    buffer (PCG64 keeps half of a 64-bit draw for the next call) is the one numpy uses."""
    if not 1 <= n <= 1 << 32:
        return int(rng.integers(n))
    if n == 1:
        return 0  # numpy draws nothing for a range of one value
    iface = rng.bit_generator.ctypes  # made once per bit generator, then kept by it
    next32, state = iface.next_uint32, iface.state_address
    if n == 1 << 32:
        return int(next32(state))
    m: int = next32(state) * n
    leftover = m & 0xFFFFFFFF
    if leftover < n:
        threshold = (0xFFFFFFFF - (n - 1)) % n
        while leftover < threshold:
            m = next32(state) * n
            leftover = m & 0xFFFFFFFF
    return m >> 32


def stream(rng: np.random.Generator) -> Any:
    """`rng` for single draws: a Stream over its bit generator when the compiled build runs,
    else `rng` itself. Either gives the same values of the same stream; anything a Stream does
    not draw itself is the generator's own."""
    global _stream_type
    if _stream_type is _UNDECIDED:
        _stream_type = _compiled_stream()
    return rng if _stream_type is None else _stream_type(rng)


def _compiled_stream() -> Any:
    """core/_streams.c's Stream if this module runs compiled and it is built, else None: with
    COLEARN_PURE=1 or a stale build the sources run, and so does numpy's Generator."""
    me = sys.modules.get(__name__)
    if not isinstance(getattr(me, "__loader__", None), importlib.machinery.ExtensionFileLoader):
        return None
    try:
        from colearn_cli.core._streams import Stream  # type: ignore[import-not-found]
    except ImportError:
        return None
    return Stream


_UNDECIDED: Any = object()
_stream_type: Any = _UNDECIDED
