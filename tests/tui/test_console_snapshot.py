"""A snapshot of the console after the first set of a seeded simulated participant."""

from __future__ import annotations

from pathlib import Path

from colearn_cli.live.runner import WAITING
from colearn_cli.tui.console import make_console
from colearn_cli.tui.questionnaire import QuestionnaireScreen
from tests.tui.console_setup import live_run, until


def test_console_after_the_first_set(snap_compare, tmp_path: Path) -> None:
    run = live_run(tmp_path, human="taker", seed=11)
    app = make_console(run)

    async def first_set(pilot) -> None:  # noqa: ANN001
        await until(pilot, lambda: run.state == WAITING)
        await pilot.press("space")
        await until(pilot, lambda: isinstance(app.screen, QuestionnaireScreen))
        await pilot.press(*"556565655454645")
        await pilot.press("enter")
        await until(
            pilot,
            lambda: run.state == WAITING and app.set_index == 2 and len(app.screen_stack) == 1,
        )
        await pilot.pause(0.2)

    try:
        assert snap_compare(app, terminal_size=(160, 48), run_before=first_set)
    finally:
        run.close()
