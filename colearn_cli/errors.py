"""Errors that reach a person as one clear line, and the exit code each kind gets.

| code | meaning |
|------|---------|
| 0 | done |
| 1 | the environment stopped a well-formed command: a folder that does not exist, a file or
      folder that cannot be written, a busy, damaged or newer database, a full disk, a port
      another program holds, a lab that does not answer (`EnvironmentFailure`, and SQLite's
      and the OS's own errors); also a command that did not do its job by design: `profiles
      check` with a failed expectation, a cancelled questionnaire, a withdrawal not
      confirmed, `doctor` finding a part that does not answer |
| 2 | usage: the command or a file it names is wrong (a bad value, an unknown participant, a
      protocol file without a name); it can only work once the person changes it |
| 3 | `colearn run --headless --world ros`: a watchdog stop ended the run (continue with --resume) |
| 130 | interrupted (ctrl+c) |

`exit_code` is the one place that maps an error to 1 or 2.
"""

from __future__ import annotations

#: exit codes (the table above)
EXIT_ENVIRONMENT = 1
EXIT_USAGE = 2


class UsageError(ValueError):
    """Bad input: say what is wrong, where, and what is allowed."""


class WiringError(ValueError):
    """Something named on the command line cannot be built; one clear line."""


class EnvironmentFailure(RuntimeError):
    """The machine, not the command: a file system or database that cannot be used as asked
    right now (exit code 1); the line says what to check."""


def exit_code(exc: BaseException) -> int:
    """1 for the environment (EnvironmentFailure, the OS's and SQLite's own errors), else 2."""
    import sqlite3

    if isinstance(exc, (EnvironmentFailure, OSError, sqlite3.Error)):
        return EXIT_ENVIRONMENT
    return EXIT_USAGE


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
