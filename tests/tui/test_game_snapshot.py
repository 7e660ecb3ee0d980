"""What the participant sees, as snapshots: the button stage with the asteroid tracked, and the
result screen. Regenerate after a deliberate change with `pytest --snapshot-update`."""

from __future__ import annotations

from colearn_cli.core.asteroid import TaskSettings
from colearn_cli.tui.game import GameApp


class FrozenClock:
    t = 50.0

    def __call__(self) -> float:
        return self.t


def frozen_game() -> GameApp:
    app = GameApp(TaskSettings(), clock=FrozenClock(), tick_s=3600)
    app.sound.spec = "off"
    return app


async def tracked_button_stage(pilot) -> None:
    app = pilot.app
    app.begin_episode(2, seed=11)
    await pilot.pause()
    col, row = app.field.cell_of(app.game.asteroid(app.clock()))
    await pilot.hover("#field", offset=(col, row))
    await pilot.press("space")
    app.clock.t += 1.5
    app.step()
    await pilot.pause()


def test_button_stage_with_the_asteroid_tracked(snap_compare):
    assert snap_compare(frozen_game(), terminal_size=(80, 24), run_before=tracked_button_stage)


async def result_screen(pilot) -> None:
    app = pilot.app
    app.begin_episode(5, seed=11)
    app.show_result(5, "success", 22.0)
    await pilot.pause()


def test_result_screen_shows_the_score_large(snap_compare):
    assert snap_compare(frozen_game(), terminal_size=(80, 24), run_before=result_screen)
