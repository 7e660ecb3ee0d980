"""`colearn export`: tidy CSV files from the SQLite file."""

from __future__ import annotations

from pathlib import Path
from typing import Annotated

import typer

from colearn_cli.cli.common import DbOption, handle_errors


def register(app: typer.Typer) -> None:
    app.command("export")(export_command)


@handle_errors
def export_command(
    out: Annotated[
        Path, typer.Option("--out", help="Folder for the CSV files (created if missing).")
    ],
    db: DbOption = None,
    participant: Annotated[
        str | None, typer.Option("--participant", "-p", help="Only this participant.")
    ] = None,
    include_free_text: Annotated[
        bool,
        typer.Option(
            "--include-free-text",
            help="Also write notes, interview notes and override reasons (left out by default).",
        ),
    ] = False,
) -> None:
    """Export the study as tidy CSV: one table a file, a row per fact.

    episodes.csv (one row per episode), steps.csv (one row per robot decision), qvalues.csv
    (the Q-table after every episode, one row per phase, state and action), and participants,
    protocol_values, sessions, sets, set_measures, epsilon, pauses, game_events (if any),
    questionnaire_items, questionnaire_scores, interviews, notes and liability_overrides,
    with codebook.csv giving every column's unit and meaning (docs/export.md). Free text
    typed by people is left out unless --include-free-text.

    Example:

        colearn export --db colearn.db --out export/
    """
    from colearn_cli.analysis.export import export
    from colearn_cli.errors import UsageError
    from colearn_cli.store import Store, default_db_path

    path = default_db_path(db)
    if not path.exists():
        raise UsageError(f"--db {path}: no such database file")
    with Store(path, readonly=True) as store:
        counts = export(store, out, participant, include_free_text=include_free_text)
    for name, n in counts.items():
        typer.echo(f"{out / name}: {n} rows")
