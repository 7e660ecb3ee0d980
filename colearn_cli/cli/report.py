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
    study: Annotated[
        str | None,
        typer.Option(
            "--study",
            help="A study (studies/NAME.toml): per-condition figures and within-subject statistics.",
        ),
    ] = None,
    simulated: Annotated[
        bool, typer.Option("--simulated", help="With --study: the simulated cohort, not people.")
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
        colearn report --study personalities --out report/   # by condition, with statistics

    With --study, OUT/ gets conditions_*.png (performance, fluency subscales, strategy and
    liability shares, performance by order position), study_blocks.csv (one row per
    participant and block, every measure) and study_summary.md (paired differences with CIs,
    Friedman, a mixed model with order position).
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
    if study is not None:
        _study_report(study, simulated, participant, path, out)
        return
    with Store(path, readonly=True) as store:
        result = make_report(store, out, [participant] if participant else None)
    for figure in result.figures:
        typer.echo(str(figure))
    typer.echo(
        f"{result.summary} ({len(result.participants)} participant(s), {len(result.figures)} figures)"
    )


def _study_report(
    study: str, simulated: bool, participant: str | None, path: Path, out: Path
) -> None:
    from colearn_cli.analysis.conditions import condition_report
    from colearn_cli.core.design import load_study
    from colearn_cli.errors import UsageError
    from colearn_cli.store import Store

    if participant is not None:
        raise UsageError("--study reports the whole study; leave out --participant")
    design = load_study(study)
    with Store(path, readonly=True) as store:
        result = condition_report(store, design, out, kind="simulated" if simulated else "live")
    for figure in result.figures:
        typer.echo(str(figure))
    typer.echo(str(result.table))
    typer.echo(f"{result.summary} ({result.participants} participant(s) of {design.name})")
