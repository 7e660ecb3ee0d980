"""`colearn study`: a study design's status, simulated cohort, power curve, and reassignment."""

from __future__ import annotations

from pathlib import Path
from typing import Annotated

import typer

from colearn_cli.cli.common import DbOption, handle_errors

study_app = typer.Typer(
    name="study",
    help=(
        "Study designs (studies/NAME.toml): conditions, counterbalanced orders, blocks; "
        "enrolment status, a simulated cohort, and power by simulation."
    ),
    no_args_is_help=True,
)

StudyArg = Annotated[str, typer.Argument(metavar="NAME", help="A study name or a study file.")]


def register(app: typer.Typer) -> None:
    app.add_typer(study_app, name="study")


@study_app.command("status")
@handle_errors
def status_command(
    study: StudyArg,
    simulated: Annotated[
        bool, typer.Option("--simulated", help="Count the simulated cohort instead of people.")
    ] = False,
    db: DbOption = None,
) -> None:
    """Enrolled and finished participants, per condition and per order, and how far from balance.

    Example:

        colearn study status personalities
    """
    from colearn_cli.core.design import balance, load_study
    from colearn_cli.store import Store
    from colearn_cli.store.assignments import study_participants

    design = load_study(study)
    with Store(db) as store:
        people = study_participants(store, design.name, "simulated" if simulated else "live")
    finished = [p for p in people if p.status == "finished"]
    kind = "simulated participants" if simulated else "participants"
    typer.echo(
        f"study {design.name} ({design.design}, {design.order_scheme}): {len(people)} of "
        f"{design.participants} {kind} enrolled, {len(finished)} finished"
    )
    typer.echo("per condition: blocks finished / enrolled to meet it")
    for c in design.condition_names:
        meets = sum(c in p.order for p in people)
        done = sum(p.blocks_done.count(c) for p in people)
        typer.echo(f"  {c:<16} {done:>4} / {meets}")
    orders = design.orders()
    if orders:
        what = "group" if design.design == "between" else "order"
        typer.echo(f"per {what}: enrolled (finished)")
        for i, order in enumerate(orders):
            n = sum(p.order_index == i for p in people)
            f = sum(p.order_index == i for p in finished)
            typer.echo(f"  {i + 1:>2}  {' > '.join(order):<48} {n:>3} ({f})")
    b = balance(design, [p.order for p in people])
    left = design.participants - len(people)
    typer.echo(
        f"balance: positions off by {b['position_imbalance']}, "
        + (
            f"carry-over pairs off by {b['carryover_imbalance']}"
            if design.design == "within"
            else "groups"
        )
        + (
            f"; {left} more to reach the target"
            if left > 0
            else ("; target reached" if left == 0 else f"; {-left} over the target")
        )
    )
    if orders and len(people) % len(orders):
        typer.echo(
            f"  the orders are balanced at multiples of {len(orders)}: "
            f"{len(orders) - len(people) % len(orders)} more complete the cycle"
        )


@study_app.command("reassign")
@handle_errors
def reassign_command(
    participant_id: Annotated[str, typer.Argument(metavar="ID", help="The participant's ID.")],
    study: Annotated[str, typer.Option("--study", help="The participant's study.")],
    order: Annotated[int, typer.Option("--order", help="The order (or group) to give, from 1.")],
    reason: Annotated[str, typer.Option("--reason", help="Why (kept in the audit log).")],
    db: DbOption = None,
) -> None:
    """Give a participant who has not begun another of the study's orders; the audit log keeps
    the old and the new order and the reason.

    Example:

        colearn study reassign P-7K3Q --study personalities --order 3 --reason "left-handed pilot"
    """
    from colearn_cli.core.design import load_study
    from colearn_cli.errors import UsageError
    from colearn_cli.live.participants import require
    from colearn_cli.store import Store
    from colearn_cli.store.assignments import reassign

    if not reason.strip() or "\n" in reason:
        raise UsageError("--reason must be one non-empty line")
    design = load_study(study)
    with Store(db) as store:
        require(store, participant_id)
        old, new = reassign(store, participant_id, design, order - 1, reason.strip())
    typer.echo(f"{participant_id}: {' > '.join(old)}  ->  {' > '.join(new)}")


@study_app.command("simulate")
@handle_errors
def simulate_command(
    study: StudyArg,
    participants: Annotated[
        int | None, typer.Option("--participants", help="How many (default: the study's target).")
    ] = None,
    profiles: Annotated[
        Path | None,
        typer.Option(
            "--profiles", help="A TOML file of profile weights (default: all six evenly)."
        ),
    ] = None,
    seed: Annotated[int, typer.Option("--seed", help="The cohort's seed.")] = 1,
    world: Annotated[str, typer.Option("--world", help="events or pybullet.")] = "events",
    db: DbOption = None,
) -> None:
    """Enrol and run a simulated cohort headless: each participant gets the next order, walks
    its blocks with one learning simulated human, in simulated time.

    Example:

        colearn study simulate personalities --db cohort.db
        colearn study status personalities --simulated --db cohort.db
    """
    from colearn_cli.core.design import load_study
    from colearn_cli.store import Store
    from colearn_cli.sweeps.cohort import EVEN_MIX, load_mix, simulate_cohort
    from colearn_cli.wiring import command_line

    design = load_study(study)
    mix = load_mix(profiles) if profiles else EVEN_MIX
    with Store(db, durable=False) as store:
        runs = simulate_cohort(
            store,
            design,
            participants=participants,
            mix=mix,
            seed=seed,
            world=world,
            command=command_line(),
        )
        where = store.where
    typer.echo(f"{len(runs)} simulated participants of {design.name} in {where}")


@study_app.command("power")
@handle_errors
def power_command(
    study: StudyArg,
    n: Annotated[
        str, typer.Option("--n", help="Numbers of participants, e.g. 12,24,36.")
    ] = "12,24,36",
    replications: Annotated[
        int, typer.Option("--replications", help="Simulated studies per N.")
    ] = 100,
    profiles: Annotated[
        Path | None,
        typer.Option(
            "--profiles", help="A TOML file of profile weights (default: all six evenly)."
        ),
    ] = None,
    measure: Annotated[
        str, typer.Option("--measure", help="The per-block measure to compare.")
    ] = "performance",
    alpha: Annotated[float, typer.Option("--alpha", help="The test's significance level.")] = 0.05,
    workers: Annotated[int, typer.Option("--workers", help="Worker processes.")] = 1,
    executor: Annotated[str, typer.Option("--executor", help="local or dask.")] = "local",
    scheduler: Annotated[
        str | None, typer.Option("--scheduler", help="Dask scheduler address.")
    ] = None,
    out: Annotated[
        Path | None, typer.Option("--out", help="The figure (PNG); default power-NAME.png.")
    ] = None,
    db: DbOption = None,
) -> None:
    """Power by simulation: the whole design run many times with simulated participants, each
    replication analysed with paired differences (and Friedman across all conditions); per N
    the probability of detecting each difference at alpha, with its Monte-Carlo error.

    Runs are kept in the database and reused: more replications or a larger N compute only
    what is missing.

    Example:

        colearn study power personalities --n 12,24,36 --replications 200 --workers 2
    """
    from colearn_cli.analysis.stats import Observation, within_tests
    from colearn_cli.core.design import load_study
    from colearn_cli.errors import UsageError
    from colearn_cli.store import Store
    from colearn_cli.sweeps.cohort import EVEN_MIX, load_mix
    from colearn_cli.sweeps.power import plan_power, power_curve, power_figure, run_power

    try:
        ns = sorted({int(x) for x in n.split(",") if x.strip()})
    except ValueError:
        raise UsageError(f"--n {n!r} is not a list of numbers; example: --n 12,24,36") from None
    design = load_study(study)
    mix = load_mix(profiles) if profiles else EVEN_MIX
    plan = plan_power(design, mix, ns, replications)
    with Store(db, durable=False) as store:
        outcome = run_power(
            store,
            design,
            plan,
            workers=workers,
            executor=executor,
            scheduler=scheduler,
            on_start=lambda total, have: typer.echo(
                f"{total} simulated participants ({replications} replications up to N = {max(ns)}): "
                f"{have} reused, {total - have} to run",
                err=True,
            ),
        )
        rows = power_curve(  # reads the runs back replication by replication
            design,
            outcome.results,
            ns,
            measure=measure,
            alpha=alpha,
            analyse=lambda obs, conds: within_tests(obs, conds, with_mixed=False),
            observation=Observation,
        )
    orders = design.orders()
    typer.echo(
        f"{design.name}: probability of detecting each difference in {measure} at alpha {alpha:g}"
        f" ({replications} replications; +- is the Monte-Carlo standard error)"
    )
    for size in ns:
        note = ""
        if orders and size % len(orders):
            note = f"  (not a multiple of the {len(orders)} orders: unbalanced)"
        typer.echo(f"N = {size}{note}")
        for r in (r for r in rows if r.n == size):
            diff = (
                "" if r.mean_difference is None else f"  mean difference {r.mean_difference:+.2f}"
            )
            typer.echo(f"  {r.comparison:<32} {r.power:5.2f} +- {r.mc_error:.2f}{diff}")
    path = power_figure(
        rows,
        out or Path(f"power-{design.name}.png"),
        title=design.name,
        alpha=alpha,
        measure=measure,
    )
    typer.echo(f"figure: {path}", err=True)
