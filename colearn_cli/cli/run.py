"""`colearn run`: a live participant through the protocol's sets, with the experimenter's console."""

from __future__ import annotations

from typing import Annotated

import typer

from colearn_cli.cli.common import DbOption, ParticipantOption, given_on_the_line, handle_errors


def register(app: typer.Typer) -> None:
    from colearn_cli.tui.key_table import keys_help

    # the keys come from the console's own list (no UI import: the help stays quick)
    app.command("run", help=(run_command.__doc__ or "").replace("{keys}", keys_help()))(run_command)


#: `colearn run`'s parameters that say how a run runs (live/settings.py's SETTINGS)
SETTING_PARAMS = {
    "world": "world",
    "human": "human",
    "speed": "speed",
    "hardware": "hardware",
    "game": "game",
    "game_view": "game_view",
    "gui": "gui",
}


@handle_errors
def run_command(
    ctx: typer.Context,
    participant: ParticipantOption,
    protocol: Annotated[
        str | None,
        typer.Option(
            "--protocol",
            help="Protocol name or TOML path; only before the first set (default: the one the participant was enrolled with).",
            show_default=False,
        ),
    ] = None,
    world: Annotated[
        str,
        typer.Option(
            "--world", help="events (no physics), pybullet (physics) or ros (the real robot)."
        ),
    ] = "events",
    human: Annotated[
        str | None,
        typer.Option(
            "--human",
            help="Who plays the human in a simulated world: keyboard (a person at the keys), a profile (trainer, puller, taker, overloaded, switcher, explorer) or module:Class. Default: keyboard.",
            show_default=False,
        ),
    ] = None,
    set_no: Annotated[
        int | None,
        typer.Option(
            "--set", help="Start at this set (1..sets) with its full time.", show_default=False
        ),
    ] = None,
    resume: Annotated[
        bool,
        typer.Option(
            "--resume",
            help="Continue the run that stopped (after a quit or a crash) as it ran: the same world, human with what it learned, speed, hardware and game flags.",
        ),
    ] = False,
    fresh_human: Annotated[
        bool,
        typer.Option(
            "--fresh-human",
            help="With --resume: go on with a new human (a different --human or --world); the robot keeps what it learned, the human starts anew.",
        ),
    ] = False,
    seed: Annotated[
        int | None,
        typer.Option(
            "--seed",
            help="Seed of the participant's random streams (robot, world, simulated human), fixed at the first run: the same seed gives the same simulated run. Default: drawn at random.",
            show_default=False,
        ),
    ] = None,
    speed: Annotated[
        float,
        typer.Option(
            "--speed",
            help="Real-time factor of a simulated world: 1 real time, 4 four times faster, 0 as fast as possible.",
        ),
    ] = 1.0,
    hardware: Annotated[
        str | None,
        typer.Option(
            "--hardware",
            help="--world ros: the hardware profile (protocols/hardware/NAME or a TOML path).",
            show_default=False,
        ),
    ] = None,
    game: Annotated[
        bool,
        typer.Option(
            "--game",
            help="--world ros: listen for the participant's asteroid game (`colearn game --connect 127.0.0.1:PORT`, PORT the protocol's game_port).",
        ),
    ] = False,
    game_view: Annotated[
        bool,
        typer.Option(
            "--game-view",
            help="Show the simulated participant on `colearn game --connect 127.0.0.1:PORT --view` (PORT: the protocol's game_port).",
        ),
    ] = False,
    gui: Annotated[
        bool, typer.Option("--gui", help="--world pybullet: open the physics window.")
    ] = False,
    headless: Annotated[
        bool,
        typer.Option(
            "--headless",
            help="No console: start every set at once and print one line per stored episode.",
        ),
    ] = False,
    db: DbOption = None,
) -> None:
    """Run a participant's sets in one console: set, questionnaire, next set, ..., interview.

    Every finished episode is stored at once with its steps and the robot's state, so a crash loses at most the episode in progress; `--resume` records that one as aborted and goes on in the same set with the time that was left.

    {keys}

    With --world ros --headless a watchdog stop of the robot ends the run with exit code 3; continue with --resume.

    Example:

        colearn run --participant P-7K3Q --human keyboard
        colearn run --participant P-7K3Q --human puller --speed 4
        colearn run --participant P-7K3Q --resume
        colearn run --participant P-7K3Q --resume --human keyboard --fresh-human
    """
    from colearn_cli.live.runner import RunOptions, open_run, run_headless
    from colearn_cli.live.settings import describe

    given = frozenset(key for key, param in SETTING_PARAMS.items() if given_on_the_line(ctx, param))
    opts = RunOptions(
        participant=participant,
        db=db,
        protocol=protocol,
        world=world,
        human=human,
        set_index=set_no,
        resume=resume,
        speed=None if speed == 0 else speed,
        hardware=hardware,
        gui=gui,
        game=game,
        autostart=headless,
        game_view=game_view,
        seed=seed,
        fresh_human=fresh_human,
        given=given,
    )
    run = open_run(opts)
    if resume:
        typer.echo(f"{participant}: resuming as the run ran: {describe(run.opts)}", err=True)
    view_link = None
    try:
        if run.opts.game_view:
            from colearn_cli.game.attach import attach_game_view

            view_link = attach_game_view(run)
        if headless:
            run_headless(run, out=lambda line: typer.echo(line))
        else:
            from colearn_cli.tui.console import make_console

            make_console(run).run()
    finally:
        if view_link is not None:
            view_link.close()
        run.close()
    if headless and run.watchdog_cause is not None and run.state != "finished":
        # the watchdog stopped the real robot and nobody is at a console to resume: exit 3
        typer.echo(
            f"{participant}: the watchdog stopped the robot ({run.watchdog_cause}); not finished: check the "
            f"robot and the tracking, then continue with `colearn run --participant {participant} --resume`",
            err=True,
        )
        raise typer.Exit(3)
    if run.state == "finished":
        typer.echo(f"{participant}: finished every set", err=True)
    else:
        typer.echo(
            f"{participant}: not finished; continue with `colearn run --participant {participant} --resume`",
            err=True,
        )
