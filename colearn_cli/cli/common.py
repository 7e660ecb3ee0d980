"""Shared CLI pieces: option aliases and the one-line error handling of every command."""

from __future__ import annotations

import functools
import os
import sqlite3
import sys
from collections.abc import Callable
from pathlib import Path
from typing import Annotated, Any, TypeVar

import typer

from colearn_cli.errors import EnvironmentFailure, UsageError, WiringError, exit_code

F = TypeVar("F", bound=Callable[..., Any])

TRACEBACK_ENV = "COLEARN_TRACEBACK"

DbOption = Annotated[
    Path | None,
    typer.Option(
        "--db", help="SQLite file (default: $COLEARN_DB, else ./colearn.db).", show_default=False
    ),
]
ProtocolOption = Annotated[
    str,
    typer.Option("--protocol", help="Protocol name (thesis, quick) or path to a TOML file."),
]
ParticipantOption = Annotated[
    str, typer.Option("--participant", "-p", help="Pseudonymous participant ID.")
]


def known_errors() -> tuple[type[BaseException], ...]:
    """Every error type the CLI turns into one line (exit code: errors.exit_code)."""
    from colearn_cli.core.protocol import ProtocolError
    from colearn_cli.store import StoreError

    return (UsageError, ProtocolError, StoreError, WiringError, EnvironmentFailure)


def fail(message: str, code: int = 2) -> typer.Exit:
    """Print one line to stderr and return the Exit to raise."""
    typer.echo(f"colearn: error: {message}", err=True)
    return typer.Exit(code)


def handle_errors(func: F) -> F:
    """Known errors become `colearn: error: ...` on stderr and exit code 2 (usage) or 1 (the
    environment), as errors.exit_code decides (set COLEARN_TRACEBACK=1 to see the traceback
    instead)."""

    @functools.wraps(func)
    def wrapper(*args: Any, **kwargs: Any) -> Any:
        try:
            return func(*args, **kwargs)
        except known_errors() as exc:
            if os.environ.get(TRACEBACK_ENV):
                raise
            raise fail(str(exc), exit_code(exc)) from None
        except (sqlite3.Error, OSError) as exc:
            # the environment, not the command: a file that cannot be written, a busy or
            # damaged database
            if os.environ.get(TRACEBACK_ENV):
                raise
            raise fail(environment_error(exc), exit_code(exc)) from None
        except KeyboardInterrupt:
            typer.echo("colearn: interrupted", err=True)
            raise typer.Exit(130) from None

    return wrapper  # type: ignore[return-value]


def environment_error(exc: BaseException) -> str:
    """One line for an error of the file system or of SQLite."""
    if isinstance(exc, OSError):
        where = f"{exc.filename}: " if exc.filename else ""
        return f"{where}{exc.strerror or exc}"
    text = str(exc)
    if "readonly" in text:
        return f"the database cannot be written ({text}): check the file's and its folder's permissions"
    if "locked" in text or "busy" in text:
        return f"the database is busy ({text}): another colearn is writing it; try again when it has finished"
    return f"the database: {text}"


def given_on_the_line(ctx: typer.Context, param: str) -> bool:
    """Whether the person gave `param` (on the command line or by its environment variable),
    rather than leaving it at its default."""
    source = ctx.get_parameter_source(param)
    return source is not None and source.name not in ("DEFAULT", "DEFAULT_MAP")


def stdout_is_terminal() -> bool:
    return sys.stdout.isatty()
