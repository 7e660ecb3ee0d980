"""`colearn snapshot`: a picture of the simulated handover, one frame per phase."""

from __future__ import annotations

from pathlib import Path
from typing import Annotated

import typer

from colearn_cli.cli.common import ProtocolOption, handle_errors

PICTURE_WORLDS = ("pybullet",)


def register(app: typer.Typer) -> None:
    app.command("snapshot")(snapshot_command)


@handle_errors
def snapshot_command(
    out: Annotated[Path, typer.Option("--out", help="PNG file to write (folders are created).")],
    world: Annotated[
        str, typer.Option("--world", help="The world to picture: pybullet.")
    ] = "pybullet",
    protocol: ProtocolOption = "thesis",
    seed: Annotated[int, typer.Option("--seed", help="Seed of the world's random streams.")] = 0,
) -> None:
    """Render scripted handovers in the PyBullet world at each phase into one PNG grid.

    Eight frames: the robot home with the object; on its way to a palm-up hand; drop (palm
    down) over it; released and caught (S1); serve (palm up); half open and the object pulled
    out (S3); a pull on the closed hand displacing it; released with no hand, on the floor.
    Rendered off-screen (pybullet's software renderer): no window or GPU needed.

    Example:

        colearn snapshot --world pybullet --out scene.png
    """
    from colearn_cli.core.protocol import load_protocol
    from colearn_cli.errors import UsageError

    if world not in PICTURE_WORLDS:
        raise UsageError(
            f"--world {world}: no picture of this world; allowed: {', '.join(PICTURE_WORLDS)}"
        )
    if out.suffix.lower() != ".png":
        raise UsageError(f"--out {out}: not a .png file name; allowed: a path ending in .png")
    try:
        from colearn_cli.worlds.snapshot import snapshot
    except ImportError as exc:  # pybullet or matplotlib missing
        raise UsageError(f"--world {world} is not available ({exc})") from None
    path = snapshot(load_protocol(protocol), out, seed=seed)
    typer.echo(f"{path}: 8 frames of the handover in the {world} world")
