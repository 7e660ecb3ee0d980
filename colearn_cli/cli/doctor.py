"""`colearn doctor`: check that the laboratory answers before a study (the bridge, every topic, tracking, the hand)."""

from __future__ import annotations

from pathlib import Path
from typing import Annotated

import typer

from colearn_cli.cli.calibrate import HardwareOption
from colearn_cli.cli.common import DbOption, fail, handle_errors

WORLDS = ("ros", "events", "pybullet")


def register(app: typer.Typer) -> None:
    app.command("doctor")(doctor_command)


@handle_errors
def doctor_command(
    world: Annotated[
        str | None,
        typer.Option(
            "--world",
            help="The world to check: ros (the real robot, the default without --db); simulated worlds need no check.",
            show_default=False,
        ),
    ] = None,
    hardware: HardwareOption = "iiwa_stack",
    seconds: Annotated[
        float,
        typer.Option("--seconds", min=0.2, max=120.0, help="How long to listen to every topic."),
    ] = 3.0,
    db: DbOption = None,
    upgrade: Annotated[
        bool,
        typer.Option(
            "--upgrade",
            help="With --db: bring a file written by an older colearn to this colearn's schema.",
        ),
    ] = False,
) -> None:
    """Connect to the robot's rosbridge and the tracker, list which topics answer at what rate,
    show the glove and the hand, and say plainly what is missing. It commands nothing.

    Exit code 0 when everything answers fast enough for the watchdog, 1 when something is missing.

    With --db: the study file's schema version against this colearn's (a read command refuses
    a file of an older schema until `--upgrade` brings it up; a newer one is always refused).

    Example:

        colearn doctor --world ros --hardware protocols/hardware/mylab.toml --seconds 5
        colearn doctor --db study.db
    """
    if db is not None:
        _check_db(db, upgrade)
        if world is None:
            return
    elif upgrade:
        raise fail("--upgrade needs --db PATH")
    world = world or "ros"
    if world not in WORLDS:
        raise fail(f"--world {world!r} is not a world; allowed: {', '.join(WORLDS)}")
    if world != "ros":
        typer.echo(f"--world {world} is simulated: nothing to check.")
        return
    from colearn_cli.worlds.hardware import HardwareError, load_hardware
    from colearn_cli.worlds.rosprobe import format_report, probe

    try:
        profile = load_hardware(hardware)
    except HardwareError as exc:
        raise fail(str(exc)) from None
    typer.echo(f"Checking {profile.name} for {seconds:g} s ...")
    report = probe(profile, seconds)
    for line in format_report(report):
        typer.echo(line)
    if not report.ok:
        raise typer.Exit(1)


def _check_db(db: Path, upgrade: bool) -> None:
    from colearn_cli.store import Store
    from colearn_cli.store.schema import SCHEMA_VERSION, StoreError

    try:
        with Store(db, readonly=True) as store:
            version = store.schema_version
    except StoreError as exc:
        if not upgrade or "older than" not in str(exc):
            raise
        with Store(db) as store:
            typer.echo(f"{db}: upgraded to schema version {store.schema_version}")
            version = store.schema_version
    typer.echo(f"{db}: schema version {version} (this colearn: {SCHEMA_VERSION})")
