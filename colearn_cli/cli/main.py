"""The `colearn` command: one Typer app, one module per noun."""

from __future__ import annotations

import importlib

import typer

app = typer.Typer(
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
)

for _name in COMMANDS:
    importlib.import_module(f"colearn_cli.cli.{_name}").register(app)


def main() -> None:
    app()


if __name__ == "__main__":
    main()
