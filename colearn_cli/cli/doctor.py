"""`colearn doctor`: check that the laboratory answers before a study (the bridge, every topic, tracking, the hand)."""

from __future__ import annotations

from typing import Annotated

import typer

from colearn_cli.cli.calibrate import HardwareOption
from colearn_cli.cli.common import fail, handle_errors

WORLDS = ("ros", "events", "pybullet")


def register(app: typer.Typer) -> None:
    app.command("doctor")(doctor_command)


@handle_errors
def doctor_command(
    world: Annotated[
        str,
        typer.Option(
            "--world",
            help="The world to check: ros (the real robot); simulated worlds need no check.",
        ),
    ] = "ros",
    hardware: HardwareOption = "iiwa_stack",
    seconds: Annotated[
        float,
        typer.Option("--seconds", min=0.2, max=120.0, help="How long to listen to every topic."),
    ] = 3.0,
) -> None:
    """Connect to the robot's rosbridge and the tracker, list which topics answer at what rate,
    show the glove and the hand, and say plainly what is missing. It commands nothing.

    Exit code 0 when everything answers fast enough for the watchdog, 1 when something is missing.

    Example:

        colearn doctor --world ros --hardware protocols/hardware/mylab.toml --seconds 5
    """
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
