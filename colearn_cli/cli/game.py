"""`colearn game`: the participant's asteroid game, for a second terminal facing the participant."""

from __future__ import annotations

import re
from typing import Annotated

import typer

from colearn_cli.cli.common import ProtocolOption, fail, handle_errors

SOUNDS_HELP = "bell (the terminal bell), off, or a path to a .wav file (played through sounddevice if installed, else the bell)."


def register(app: typer.Typer) -> None:
    app.command("game")(game_command)


@handle_errors
def game_command(
    connect: Annotated[
        str | None,
        typer.Option(
            "--connect",
            help="The runner's address, HOST:PORT (colearn run listens on 127.0.0.1:game_port).",
        ),
    ] = None,
    protocol: ProtocolOption = "thesis",
    practice: Annotated[
        bool,
        typer.Option(
            "--practice", help="Play alone, without a runner: tracking and the button, no robot."
        ),
    ] = False,
    view: Annotated[
        bool,
        typer.Option(
            "--view",
            "--game-view",
            help="Watch: the runner's simulated participant plays on this screen.",
        ),
    ] = False,
    sound: Annotated[str, typer.Option("--sound", help=SOUNDS_HELP)] = "bell",
    seed: Annotated[int, typer.Option("--seed", help="The asteroid path's seed in practice.")] = 1,
) -> None:
    """Show the asteroid game: track the asteroid with the mouse, hold the button, see the score.

    The participant keeps the mouse pointer on the moving asteroid (the ring turns red when
    it is lost) and holds the button (the protocol's hold_key: a key, or "mouse" for a mouse
    button) until the blue loading bar is full, then lets go: the red bar counts the episode
    down while the robot hands the object over. The result screen shows the score the robot
    gets too (10 + seconds left, or -10), with a sound. Settings come from the runner when
    connected, else from --protocol. Terminals send no key-release events, so a held key is
    seen through its auto-repeat (see docs/game.md). Quit with ctrl+q.

    Example:

        colearn game --connect 127.0.0.1:8765
    """
    from colearn_cli.core.asteroid import TaskSettings
    from colearn_cli.core.protocol import load_protocol
    from colearn_cli.game.link import parse_address
    from colearn_cli.game.protocol import PLAY, VIEW
    from colearn_cli.tui.game import make_game_app

    if view and connect is None:
        raise fail("--view watches a runner's simulated participant; give --connect HOST:PORT")
    if connect is None and not practice:
        raise fail("give --connect HOST:PORT (the runner's address) or --practice")
    if connect is not None and practice:
        raise fail("--practice plays alone; leave out --connect")
    address = None
    if connect is not None:
        try:
            address = parse_address(connect)
        except ValueError as exc:
            raise fail(str(exc)) from None
    settings = TaskSettings.from_mapping(load_protocol(protocol))
    if not re.fullmatch(r"mouse|[a-z0-9_]+(\+[a-z0-9_]+)*", settings.hold_key):
        raise fail(
            f"task.hold_key = {settings.hold_key!r} is not a key name; allowed: mouse, or a "
            "Textual key name in lower case (space, enter, f, ctrl+b, ...)"
        )
    app = make_game_app(
        settings,
        connect=address,
        mode=VIEW if view else PLAY,
        practice=practice,
        sound=sound,
        seed=seed,
    )
    app.run()
