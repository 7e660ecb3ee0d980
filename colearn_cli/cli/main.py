"""The `colearn` command: one Typer app, one module per noun."""

from __future__ import annotations

import importlib
import sys
from collections.abc import Sequence
from typing import Annotated, Any

import typer
from typer.core import TyperGroup

from colearn_cli.cli import absent_values

absent_values.install()  # an option left out builds no pydantic adapter


def _click_errors() -> tuple[type[Exception], type[Exception], type[BaseException]]:
    """(UsageError, NoArgsIsHelpError, Abort) of the click that Typer runs on (its own copy)."""
    from typer._click.exceptions import NoArgsIsHelpError, UsageError

    return UsageError, NoArgsIsHelpError, typer.Abort


def reflow(text: str | None) -> str | None:
    """Help text with each prose paragraph on one line, so that the terminal wraps it cleanly
    at its width (a docstring's own line breaks left ragged lines at 80 columns); indented
    blocks (the examples) keep their lines."""
    if not text:
        return text
    paragraphs = []
    for block in text.split("\n\n"):
        lines = block.splitlines()
        if any(line.startswith((" ", "\t")) for line in lines):
            paragraphs.append(block)
        else:
            paragraphs.append(" ".join(line.strip() for line in lines))
    return "\n\n".join(paragraphs)


def _reflow_all(command: Any) -> None:
    for sub in getattr(command, "commands", {}).values():
        sub.help = reflow(sub.help)
        _reflow_all(sub)


class ColearnGroup(TyperGroup):
    """The `colearn` group: a usage error (unknown option, `--speed abc`) is one line on stderr,
    `colearn: error: ...`, and exit code 2, like every other refusal; help paragraphs reflowed."""

    def __init__(self, *args: Any, **kwargs: Any) -> None:
        super().__init__(*args, **kwargs)
        self.help = reflow(self.help)
        _reflow_all(self)

    def main(
        self,
        args: Sequence[str] | None = None,
        prog_name: str | None = None,
        complete_var: str | None = None,
        standalone_mode: bool = True,
        windows_expand_args: bool = True,
        **extra: Any,
    ) -> Any:
        if not standalone_mode:
            return super().main(
                args, prog_name, complete_var, standalone_mode, windows_expand_args, **extra
            )
        usage_error, no_args, abort = _click_errors()
        try:
            code = super().main(args, prog_name, complete_var, False, windows_expand_args, **extra)
        except no_args as exc:
            exc.show()  # type: ignore[attr-defined]  # `colearn` alone: the help
            sys.exit(0)
        except usage_error as exc:
            where = exc.ctx.command_path if exc.ctx is not None else "colearn"  # type: ignore[attr-defined]
            message = " ".join(exc.format_message().split())  # type: ignore[attr-defined]
            typer.echo(f"colearn: error: {message} (see `{where} --help`)", err=True)
            sys.exit(2)
        except abort:
            typer.echo("colearn: interrupted", err=True)
            sys.exit(130)
        sys.exit(code if isinstance(code, int) else 0)


app = typer.Typer(
    cls=ColearnGroup,
    name="colearn",
    help=(
        "Run embodied human-robot co-learning studies of an object handover: enrol "
        "participants, run their sets with a learning robot, ask the questionnaire and the "
        "interview, keep everything in one SQLite file, export and plot it.\n\n"
        "The database holds pseudonymous IDs only: no names or contact data."
    ),
    no_args_is_help=True,
    add_completion=False,
    pretty_exceptions_enable=False,
)


def quiet_libraries(verbose: bool) -> None:
    """Third-party libraries log through Python's logging (the rosbridge client's websocket
    layer warns "dropping connection to peer ..."): silent unless --verbose, which sends every
    library's messages of level INFO and up to stderr."""
    import logging

    root = logging.getLogger()
    if verbose:
        logging.basicConfig(
            level=logging.INFO, stream=sys.stderr, format="%(levelname)s %(name)s: %(message)s"
        )
    elif not root.handlers:
        root.addHandler(logging.NullHandler())  # no "last resort" printing of warnings


@app.callback()
def _options(
    verbose: Annotated[
        bool,
        typer.Option(
            "--verbose",
            help="Show the log messages of the libraries colearn uses (rosbridge client, ...) on stderr.",
        ),
    ] = False,
) -> None:
    quiet_libraries(verbose)


#: modules of colearn_cli.cli, each with register(app)
COMMANDS: tuple[str, ...] = (
    "simulate",
    "export",
    "protocol",
    "questionnaire",
    "interview",
    "game",
    "report",
    "sweep",
    "participant",
    "run",
    "calibrate",
    "doctor",
    "snapshot",
    "study",
    "profiles",
)

for _name in COMMANDS:
    importlib.import_module(f"colearn_cli.cli.{_name}").register(app)


def main() -> None:
    app()


if __name__ == "__main__":
    main()
