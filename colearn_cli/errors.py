"""Errors that reach a person as one clear line and exit code 2."""

from __future__ import annotations


class UsageError(ValueError):
    """Bad input: say what is wrong, where, and what is allowed."""


class WiringError(ValueError):
    """Something named on the command line cannot be built; one clear line."""


def check_number(
    what: str, value: float, lo: float, hi: float, *, allowed: str | None = None
) -> float:
    """`value` if it is a finite number in [lo, hi]; else a UsageError naming `what` (e.g.
    "--speed") and what is allowed. Checked before anything is written."""
    import math

    ok = (
        isinstance(value, (int, float))
        and not isinstance(value, bool)
        and (isinstance(value, int) or math.isfinite(value))
        and lo <= value <= hi
    )
    if not ok:
        raise UsageError(
            f"{what} {_show(value)} is not allowed; allowed: {allowed or f'{lo:g}..{hi:g}'}"
        )
    return value


def _show(value: object) -> str:
    if isinstance(value, int) and not isinstance(value, bool) and abs(value) > 10**12:
        return f"{value:.3g}"
    return str(value)
