"""`colearn report`: the thesis' figures and a summary, from the study file."""

from __future__ import annotations

from pathlib import Path
from typing import Annotated

import typer

from colearn_cli.cli.common import DbOption, fail, handle_errors


def register(app: typer.Typer) -> None:
    app.command("report")(report_command)


@handle_errors
def report_command(
    out: Annotated[
        Path,
        typer.Option("--out", help="Folder for the figures and summary.md (created if missing)."),
    ],
    participant: Annotated[
        str | None, typer.Option("--participant", "-p", help="Only this participant.")
    ] = None,
    all_: Annotated[
        bool,
        typer.Option(
            "--all", help="Every participant (the default), with study figures of one panel each."
        ),
    ] = False,
    db: DbOption = None,
) -> None:
    """Draw the thesis' figures (PNG) and write summary.md with the per-set table and R1..R5 indicators.

    Per participant, in OUT/<participant>/: fig5_strategies.png (strategy shares per set),
    fig6_performance_fluency.png (performance rate and perceived fluency per set),
    fig7_liability.png (relative liability per set), fig8_preference.png (P_palm_up and
    P_palm_down over the episodes, set boundaries dashed) and episode_strip.png (a dot per
    episode, a row per set). With several participants, OUT/ gets the same figures with one
    panel per participant.

    Example:

        colearn report --db colearn.db --out report/ --all
    """
    from colearn_cli.analysis.report import make_report
    from colearn_cli.errors import UsageError
    from colearn_cli.store import Store, default_db_path

    if participant is not None and all_:
        raise fail(
            "--participant and --all exclude each other; give one (or neither, for every participant)"
        )
    path = default_db_path(db)
    if not path.exists():
        raise UsageError(f"--db {path}: no such database file")
    with Store(path) as store:
        result = make_report(store, out, [participant] if participant else None)
    for figure in result.figures:
        typer.echo(str(figure))
    typer.echo(
        f"{result.summary} ({len(result.participants)} participant(s), {len(result.figures)} figures)"
    )
