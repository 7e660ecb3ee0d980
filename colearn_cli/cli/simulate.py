"""`colearn simulate`: a headless simulated study on the SQLite file."""

from __future__ import annotations

from typing import Annotated

import typer

from colearn_cli.cli.common import DbOption, ProtocolOption, handle_errors

#: the largest seed the study file can hold (SQLite's INTEGER is 64-bit signed)
MAX_SEED = 2**63 - 1
MAX_PARTICIPANTS = 10_000


def register(app: typer.Typer) -> None:
    app.command("simulate")(simulate_command)


def _parse_overrides(pairs: list[str]) -> dict[str, str]:
    from colearn_cli.errors import UsageError

    out = {}
    for pair in pairs:
        key, sep, value = pair.partition("=")
        if not sep or not key:
            raise UsageError(f"--set {pair!r} is not KEY=VALUE; example: --set alpha=0.5")
        out[key.strip()] = value
    return out


@handle_errors
def simulate_command(
    participants: Annotated[
        int | None,
        typer.Option(
            "--participants",
            "-n",
            help="How many simulated participants (default: one per profile).",
        ),
    ] = None,
    profile: Annotated[
        str,
        typer.Option(
            "--profile",
            help="Human profile(s), comma-separated, or module:Class; participants cycle through them.",
        ),
    ] = "trainer,puller,taker,overloaded,switcher,explorer",
    protocol: ProtocolOption = "thesis",
    seed: Annotated[
        int, typer.Option("--seed", help="Seed of every random stream; same seed, same data.")
    ] = 1,
    db: DbOption = None,
    world: Annotated[
        str, typer.Option("--world", help="events (fast, no physics) or pybullet (physics).")
    ] = "events",
    override: Annotated[
        list[str] | None,
        typer.Option("--set", help="Override a protocol value: KEY=VALUE (repeatable)."),
    ] = None,
    list_profiles: Annotated[
        bool, typer.Option("--list-profiles", help="Describe the built-in human profiles and exit.")
    ] = False,
    quiet: Annotated[
        bool, typer.Option("--quiet", "-q", help="No progress bar and no table.")
    ] = False,
) -> None:
    """Run a simulated study: learning simulated humans with the learning robot, in simulated time.

    With no options: six participants, one per profile, the thesis protocol (4 x 600 s),
    seed 1, into ./colearn.db. Re-running with the same seed replaces those simulated
    participants with identical data.

    Example:

        colearn simulate --participants 12 --profile puller,taker --protocol quick --seed 7
    """
    from colearn_cli.core.humans import PROFILES
    from colearn_cli.core.protocol import load_protocol
    from colearn_cli.errors import check_number

    if list_profiles:
        width = max(len(n) for n in PROFILES)
        for name, p in PROFILES.items():
            typer.echo(f"{name:<{width}}  {p.description}")
        return
    from rich.console import Console
    from rich.progress import BarColumn, MofNCompleteColumn, Progress, TextColumn, TimeElapsedColumn

    from colearn_cli.analysis.report_table import study_table
    from colearn_cli.store import Store
    from colearn_cli.sweeps.simulate import plan, simulate

    check_number("--seed", seed, 0, MAX_SEED, allowed=f"a whole number from 0 to {MAX_SEED}")
    if participants is not None:
        check_number("--participants", participants, 1, MAX_PARTICIPANTS)
    proto = load_protocol(protocol)
    if override:
        proto = proto.with_overrides(_parse_overrides(override), origin="--set")
    profiles = [p.strip() for p in profile.split(",") if p.strip()]
    planned = plan(profiles, participants)
    console = Console(stderr=True)
    # synchronous NORMAL, as a sweep's or a power run's file: a power cut can lose the last
    # simulated participants, never corrupt the file, and the same command re-creates them
    with Store(db, durable=False) as store:
        if quiet:
            runs = simulate(
                store, proto, profiles, participants=participants, seed=seed, world=world
            )
        else:
            with Progress(
                TextColumn("simulating"),
                BarColumn(),
                MofNCompleteColumn(),
                TextColumn("episodes"),
                TimeElapsedColumn(),
                console=console,
                transient=True,
            ) as progress:
                task = progress.add_task("episodes", total=None)
                runs = simulate(
                    store,
                    proto,
                    profiles,
                    participants=participants,
                    seed=seed,
                    world=world,
                    on_episode=lambda n: progress.advance(task, n),
                )
        if not quiet:
            Console(width=None if Console().is_terminal else 120).print(
                study_table(store, [r.participant_id for r in runs])
            )
        typer.echo(
            f"{len(runs)} simulated participants ({len(planned)} planned) written to {store.where}",
            err=True,
        )
