"""Errors that reach a person as one clear line and exit code 2."""

from __future__ import annotations


class UsageError(ValueError):
    """Bad input: say what is wrong, where, and what is allowed."""


def known_errors() -> tuple[type[BaseException], ...]:
    """Every error type the CLI turns into one line and exit code 2."""
    from colearn_cli.core.protocol import ProtocolError
    from colearn_cli.store import StoreError
    from colearn_cli.wiring import WiringError

    return (UsageError, ProtocolError, StoreError, WiringError)
