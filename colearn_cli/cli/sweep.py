"""`colearn sweep` and `colearn sweep report`: simulated studies over protocol variants."""

from __future__ import annotations

from pathlib import Path
from typing import Annotated

import typer

from colearn_cli.cli.common import DbOption, ProtocolOption, handle_errors

ALL_PROFILES = "trainer,puller,taker,overloaded,switcher,explorer"

sweep_app = typer.Typer(
    no_args_is_help=False,
)


def register(app: typer.Typer) -> None:
    app.add_typer(sweep_app, name="sweep")


@sweep_app.callback(invoke_without_command=True)
@handle_errors
def sweep_command(
    ctx: typer.Context,
    vary: Annotated[
        list[str] | None,
        typer.Option(
            "--vary",
            help="KEY=V1,V2,...: a protocol key and its values (repeatable; the variants are every combination).",
        ),
    ] = None,
    profiles: Annotated[
        str, typer.Option("--profiles", help="Human profiles, comma-separated, or module:Class.")
    ] = ALL_PROFILES,
    seeds: Annotated[
        int,
        typer.Option(
            "--seeds", help="Seeds per variant and profile: first-seed .. first-seed+N-1."
        ),
    ] = 5,
    first_seed: Annotated[int, typer.Option("--first-seed", help="The first seed.")] = 1,
    protocol: ProtocolOption = "thesis",
    db: DbOption = None,
    name: Annotated[
        str,
        typer.Option("--name", help="The sweep's name in the database (re-running it resumes)."),
    ] = "sweep",
    world: Annotated[
        str, typer.Option("--world", help="events (fast, no physics) or pybullet.")
    ] = "events",
    workers: Annotated[
        int,
        typer.Option(
            "--workers", "-j", help="Processes computing runs in parallel (1: in this process)."
        ),
    ] = 1,
    executor: Annotated[
        str,
        typer.Option(
            "--executor", help="local (processes on this machine) or dask (an existing cluster)."
        ),
    ] = "local",
    scheduler: Annotated[
        str | None,
        typer.Option(
            "--scheduler",
            help="Dask scheduler address for --executor dask, e.g. tcp://10.0.0.5:8786.",
        ),
    ] = None,
    quiet: Annotated[bool, typer.Option("--quiet", "-q", help="No progress bar.")] = False,
) -> None:
    """Run a sweep: every variant x profile x seed as one simulated participant, in one database.

    Each run is recorded with its variant; runs already finished in the database are
    skipped, so re-running the same command resumes an interrupted sweep. Then
    `colearn sweep report` summarises the per-run measures (docs/sweeps.md).

    Example:

        colearn sweep --vary decomposition=true,false --vary lambda=0,0.8 --profiles switcher,trainer --seeds 10 --workers 2 --db sweep.db

        colearn sweep report --db sweep.db --out sweep-report
    """
    if ctx.invoked_subcommand is not None:
        return
    from rich.console import Console
    from rich.progress import (
        BarColumn,
        MofNCompleteColumn,
        Progress,
        TextColumn,
        TimeElapsedColumn,
        TimeRemainingColumn,
    )

    from colearn_cli.core.protocol import load_protocol
    from colearn_cli.store import Store
    from colearn_cli.sweeps.sweep import parse_profiles, plan_sweep, run_sweep
    from colearn_cli.wiring import command_line

    base = load_protocol(protocol)
    command = command_line()
    plan = plan_sweep(
        name,
        base,
        vary or [],
        parse_profiles(profiles),
        seeds,
        first_seed=first_seed,
        world=world,
        command=command,
    )
    console = Console(stderr=True)
    # a lost sweep transaction is recomputed from its seed on resume: no fsync per run
    with Store(db, durable=False) as store:
        if quiet:
            out = run_sweep(
                store,
                plan,
                workers=workers,
                executor=executor,
                scheduler=scheduler,
                command=command,
            )
        else:
            with Progress(
                TextColumn("sweep {task.description}"),
                BarColumn(),
                MofNCompleteColumn(),
                TextColumn("runs"),
                TimeElapsedColumn(),
                TextColumn("ETA"),
                TimeRemainingColumn(),
                console=console,
                transient=False,
            ) as progress:
                task = progress.add_task(name, total=len(plan.runs))

                def started(total: int, skipped: int) -> None:
                    progress.update(task, total=total - skipped)
                    if skipped:
                        console.print(
                            f"{skipped} of {total} runs already finished in {store.where}: skipped"
                        )

                out = run_sweep(
                    store,
                    plan,
                    workers=workers,
                    executor=executor,
                    scheduler=scheduler,
                    command=command,
                    on_start=started,
                    on_run=lambda n: progress.advance(task, n),
                )
        ref = plan.reference.label if plan.reference else "none (no variant has the thesis values)"
        typer.echo(
            f"sweep {name}: {len(plan.variants)} variants x {len(plan.profiles)} profiles x {len(plan.seeds)} seeds"
            f" = {out.planned} runs; {out.ran} run, {out.skipped} skipped, {out.runs_per_second:.1f} runs/s;"
            f" thesis configuration: {ref}; written to {store.where}",
            err=True,
        )


@sweep_app.command("report")
@handle_errors
def report_command(
    db: DbOption = None,
    name: Annotated[
        str | None, typer.Option("--name", help="Which sweep (default: the latest).")
    ] = None,
    out: Annotated[
        Path, typer.Option("--out", help="Folder for the CSV tables and the figures.")
    ] = Path("sweep-report"),
    reference: Annotated[
        str | None,
        typer.Option(
            "--reference",
            help="The variant to compare against, as its label (default: the thesis configuration).",
        ),
    ] = None,
    figures: Annotated[
        bool, typer.Option("--figures/--no-figures", help="Write a PNG per measure.")
    ] = True,
) -> None:
    """Summarise a sweep: mean and 95 % CI of every measure per variant and profile, effect
    sizes (Hedges' g) against the thesis configuration, and a figure per measure.

    Writes runs.csv, summary.csv, effects.csv and MEASURE.png into --out.

    Example:

        colearn sweep report --db sweep.db --out sweep-report
    """
    from rich.console import Console
    from rich.table import Table

    from colearn_cli.store import Store
    from colearn_cli.sweeps.measures import MEASURES
    from colearn_cli.sweeps.report import load_sweep, write_report

    with Store(db) as store:
        sweep = load_sweep(store, name, reference)
    summary, effects, files = write_report(sweep, out, figures=figures)
    console = Console(width=None if Console().is_terminal else 160)
    shown = [m for m in MEASURES if m != "episodes"]
    table = Table(
        title=f"sweep {sweep.name}: mean ±95 % CI per variant and profile ({len(sweep.runs)} of {sweep.planned} runs finished)"
    )
    table.add_column("variant", no_wrap=True)
    table.add_column("profile", no_wrap=True)
    table.add_column("n", justify="right")
    for m in shown:
        table.add_column(m.replace("_", " "), justify="right")
    cells = {(s.variant, s.profile, s.measure): s for s in summary}
    for v in sweep.variants:
        for p in sweep.profiles:
            row = [v + (" *" if v == sweep.reference else ""), p, str(cells[(v, p, shown[0])].runs)]
            for m in shown:
                row.append(_cell(cells[(v, p, m)]))
            table.add_row(*row)
    table.caption = (
        "mean ±half-width of the 95 % CI (t); * the thesis configuration; n=k: the measure is"
        " defined in k runs only. Episodes to an event (learning pace, readaptation, switch"
        " uptake): Kaplan-Meier median (n.r.: not reached by half the runs) / restricted mean"
        " over every run, c=k censored (never reached). [ceiling]/[floor]: the mean sits within"
        " 5 % of the measure's bound. The CIs are in summary.csv"
    )
    console.print(table)
    for line in room_warnings(summary):
        typer.echo(line, err=True)
    if effects:
        et = Table(
            title=f"effect sizes against {sweep.reference}, paired by seed (d_z; the mean "
            "differences, their CIs and p, and the unpaired Hedges' g in effects.csv)"
        )
        et.add_column("variant", no_wrap=True)
        et.add_column("profile", no_wrap=True)
        for m in shown:
            et.add_column(m.replace("_", " "), justify="right")
        ecells = {(e.variant, e.profile, e.measure): e for e in effects}
        for v in sweep.variants:
            if v == sweep.reference:
                continue
            for p in sweep.profiles:
                row = [v, p]
                for m in shown:
                    e = ecells[(v, p, m)]
                    row.append("-" if e.dz is None else f"{e.dz:+.2f}")
                et.add_row(*row)
        console.print(et)
    elif len(sweep.variants) == 1:
        typer.echo("no effect sizes: the sweep has one variant only", err=True)
    else:
        typer.echo(
            "no effect sizes: no variant is the thesis configuration (use --reference LABEL)",
            err=True,
        )
    typer.echo(
        f"wrote {files.runs_csv}, {files.summary_csv}, {files.effects_csv} and {len(files.figures)} figures to {out}",
        err=True,
    )


def _cell(s) -> str:
    """One cell of the sweep table (a Summary): the mean, or the Kaplan-Meier numbers."""
    if s.censored is not None:
        med = "n.r." if s.km_median is None else f"{s.km_median:.3g}"
        rm = "-" if s.km_restricted_mean is None else f"{s.km_restricted_mean:.3g}"
        return f"{med} / {rm} c={s.censored}"
    if s.mean is None:
        return "-"
    half = "" if s.ci_hi is None else f" ±{s.ci_hi - s.mean:.2g}"
    flag = f" [{s.bound}]" if s.bound else ""
    return f"{s.mean:.3g}{half}" + ("" if s.n == s.runs else f" n={s.n}") + flag


def room_warnings(summary) -> list[str]:
    """A line for every cell whose set 1 performance leaves no room to show learning."""
    from colearn_cli.sweeps.censoring import NEEDS_ROOM

    return [
        f"{s.variant} / {s.profile}: set 1 performance {s.mean:.0f} % is at the {s.bound}: "
        f"{' and '.join(m.replace('_', ' ') for m in NEEDS_ROOM)} cannot show learning there"
        for s in summary
        if s.measure == "first_performance" and s.bound and s.mean is not None
    ]
