"""Errors that reach a person as one clear line and exit code 2."""

from __future__ import annotations


class UsageError(ValueError):
    """Bad input: say what is wrong, where, and what is allowed."""


class WiringError(ValueError):
    """Something named on the command line cannot be built; one clear line."""
