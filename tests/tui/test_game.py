"""The asteroid game on screen: the mouse tracks the asteroid, the button fills the bar, the red
bar counts down, the result shows the episode's score. A fake clock stands in for time."""

from __future__ import annotations

import asyncio
from typing import Any

import pytest

from colearn_cli.core.asteroid import TaskSettings, episode_score
from colearn_cli.core.signals import BUTTON, DONE, RUNNING, TaskStatus
from colearn_cli.game.protocol import VIEW
from colearn_cli.tui.game import Bar, GameApp, format_score

SIZE = (80, 30)


class FakeClock:
    def __init__(self, t: float = 1000.0) -> None:
        self.t = t

    def __call__(self) -> float:
        return self.t


class RecordingClient:
    """Stands in for GameClient: keeps what the game would send to the runner."""

    host, port = "127.0.0.1", 0

    def __init__(self) -> None:
        self.sent: list[tuple[str, float | None, dict[str, Any]]] = []

    def send(self, type_: str, t_mono: float | None = None, **body: Any) -> None:
        self.sent.append((type_, t_mono, body))

    async def run(self) -> None:
        await asyncio.Event().wait()

    def types(self) -> list[str]:
        return [s[0] for s in self.sent]


def game(clock: FakeClock, **settings: Any) -> tuple[GameApp, RecordingClient]:
    client = RecordingClient()
    # the frame timer is off (tick_s): the tests call step() after moving the fake clock
    app = GameApp(
        TaskSettings(**settings),
        clock=clock,
        client_factory=lambda app: client,  # type: ignore[arg-type,return-value]
        tick_s=3600,
    )
    app.sound.spec = "off"
    return app, client


async def on_asteroid(app: GameApp, pilot) -> None:
    """Put the mouse on the asteroid where it is now (path position in cells)."""
    col, row = app.field.cell_of(app.game.asteroid(app.clock()))
    await pilot.hover("#field", offset=(col, row))


async def away(app: GameApp, pilot) -> None:
    """Put the mouse in the field's corner farthest from the asteroid."""
    x, y = app.game.asteroid(app.clock())
    w, h = app.field.size
    await pilot.hover("#field", offset=(0 if x > 0.5 else w - 1, 0 if y > 0.5 else h - 1))


async def tick(app: GameApp, clock: FakeClock, pilot, dt: float) -> None:
    """Let `dt` seconds pass and draw one frame (step() updates the widgets at once)."""
    clock.t += dt
    app.step()


REPEAT_S = 0.25  # slower than a real keyboard's ~30 Hz, well inside the 0.5 s repeat window


async def hold_key(app: GameApp, clock: FakeClock, pilot, seconds: float) -> None:
    """Hold the space bar for `seconds`: the first press, then the keyboard's auto-repeat."""
    end = clock.t + seconds
    while clock.t < end - 1e-9:
        await pilot.press("space")
        await tick(app, clock, pilot, min(REPEAT_S, end - clock.t))


async def release_key(app: GameApp, clock: FakeClock, pilot) -> None:
    """Stop pressing: the game sees the release once the repeats have stopped."""
    await tick(app, clock, pilot, 0.6)


def cue(app: GameApp) -> str:
    return str(app.query_one("#cue").content)


def bar(app: GameApp) -> Bar:
    return app.query_one("#bar", Bar)


async def start_running(app: GameApp, clock: FakeClock, pilot) -> None:
    app.begin_episode(1, seed=3)
    await hold_key(app, clock, pilot, 3.2)
    await release_key(app, clock, pilot)
    await on_asteroid(app, pilot)
    assert app.game.stage == RUNNING


async def test_tracking_kept_along_the_path_never_fails():
    clock = FakeClock()
    app, client = game(clock, episode_seconds=5.0)  # shorter than 20 s: a hover costs real time
    async with app.run_test(size=SIZE) as pilot:
        await start_running(app, clock, pilot)
        for _ in range(24):  # 6 s in steps of 0.25 s, the mouse following the asteroid's path
            await tick(app, clock, pilot, 0.25)
            await on_asteroid(app, pilot)
            assert cue(app) == "● TRACKING"
        assert "task_failed" not in client.types()
        assert not app.game.status(clock.t).failed
        assert app.game.time_left(clock.t) == 0.0
        assert bar(app).label.strip() == "0.0 s"


async def test_losing_the_asteroid_past_the_grace_fails_the_episode():
    clock = FakeClock()
    app, client = game(clock, track_grace_seconds=1.0)
    async with app.run_test(size=SIZE) as pilot:
        await start_running(app, clock, pilot)
        await away(app, pilot)
        assert client.types()[-1] == "tracking_lost"
        assert cue(app).startswith("○ NOT TRACKING")
        await tick(app, clock, pilot, 0.9)
        assert "task_failed" not in client.types()
        await tick(app, clock, pilot, 0.2)
        type_, _, body = client.sent[-1]
        assert type_ == "task_failed" and body["episode"] == 1
        assert body["lost_for_s"] == pytest.approx(1.1, abs=0.06)
        assert app.game.status(clock.t).failed
        assert str(app.query_one("#hint").content) == "Asteroid lost!"


async def test_found_again_within_the_grace_keeps_the_episode():
    clock = FakeClock()
    app, client = game(clock)
    async with app.run_test(size=SIZE) as pilot:
        await start_running(app, clock, pilot)
        await away(app, pilot)
        await tick(app, clock, pilot, 0.7)
        await on_asteroid(app, pilot)
        assert client.types()[-1] == "tracking_regained"
        assert client.sent[-1][2]["lost_for_s"] == pytest.approx(0.7, abs=0.06)
        await tick(app, clock, pilot, 1.5)
        assert "task_failed" not in client.types()


async def test_early_release_resets_the_loading_bar():
    clock = FakeClock()
    app, client = game(clock, hold_seconds=3.0)
    async with app.run_test(size=SIZE) as pilot:
        app.begin_episode(1, seed=3)
        await hold_key(app, clock, pilot, 2.0)
        assert bar(app).fraction == pytest.approx(2.0 / 3.0, abs=0.03)
        await release_key(app, clock, pilot)
        type_, _, body = client.sent[-1]
        assert type_ == "button_released" and body["complete"] is False
        assert app.game.stage == BUTTON
        assert bar(app).fraction == 0.0
        # holding again starts from empty
        await hold_key(app, clock, pilot, 1.0)
        assert bar(app).fraction == pytest.approx(1.0 / 3.0, abs=0.03)


async def test_full_bar_then_release_starts_the_red_20_s_countdown():
    clock = FakeClock()
    app, client = game(clock, hold_seconds=3.0, episode_seconds=20.0)
    async with app.run_test(size=SIZE) as pilot:
        app.begin_episode(1, seed=3)
        await hold_key(app, clock, pilot, 3.1)
        assert bar(app).fraction == 1.0 and "let go" in bar(app).label
        await release_key(app, clock, pilot)
        released = [s for s in client.sent if s[0] == "button_released"]
        assert released[-1][2]["complete"] is True
        t_release = released[-1][1]
        assert bar(app).colour == "red"
        clock.t = t_release + 10.0
        await on_asteroid(app, pilot)
        await tick(app, clock, pilot, 0.0)
        assert bar(app).label.strip() == "10.0 s"
        assert bar(app).fraction == pytest.approx(0.5)
        clock.t = t_release + 20.0
        await on_asteroid(app, pilot)
        await tick(app, clock, pilot, 0.0)
        assert bar(app).label.strip() == "0.0 s" and bar(app).fraction == 0.0


async def test_a_mouse_button_is_held_and_released_exactly():
    clock = FakeClock()
    app, client = game(clock, hold_key="mouse", hold_seconds=3.0)
    async with app.run_test(size=SIZE) as pilot:
        app.begin_episode(1, seed=3)
        col, row = app.field.cell_of(app.game.asteroid(clock.t))
        await pilot.mouse_down("#field", offset=(col, row))
        assert client.types()[-1] == "button_held"
        await tick(app, clock, pilot, 1.0)
        await pilot.mouse_up("#field", offset=(col, row))
        assert client.sent[-1][0] == "button_released" and client.sent[-1][2]["complete"] is False
        await pilot.mouse_down("#field", offset=(col, row))
        await tick(app, clock, pilot, 3.0)
        await pilot.mouse_up("#field", offset=(col, row))
        assert client.sent[-1][2]["complete"] is True
        assert app.game.stage == RUNNING
        # the space bar is not the button in mouse mode
        await pilot.press("space")
        assert client.types().count("button_held") == 2


async def test_the_result_screen_shows_the_episodes_score_with_a_sound():
    clock = FakeClock()
    app, client = game(clock)
    app.sound.spec = "bell"
    async with app.run_test(size=SIZE) as pilot:
        await start_running(app, clock, pilot)
        await tick(app, clock, pilot, 8.0)
        seconds_left = app.game.time_left(clock.t)
        score = episode_score(True, round(seconds_left))
        app.show_result(1, "success", score)
        await pilot.pause()
        assert app.query_one("#result").has_class("shown")
        assert app.query_one("#score").value == format_score(score) == f"+{int(score)}"
        assert app.game.stage == DONE
        assert app.sound.played == ["bell"]


async def test_a_failure_shows_minus_ten():
    clock = FakeClock()
    app, _ = game(clock)
    async with app.run_test(size=SIZE) as pilot:
        await start_running(app, clock, pilot)
        app.show_result(1, "failure", episode_score(False, 5.0))
        await pilot.pause()
        assert app.query_one("#score").value == "-10"
        assert str(app.query_one("#outcome").content) == "Episode failed"


async def test_practice_fails_locally_when_the_asteroid_is_lost():
    clock = FakeClock()
    app = GameApp(TaskSettings(), clock=clock, practice=True, tick_s=3600)
    app.sound.spec = "off"
    async with app.run_test(size=SIZE) as pilot:
        await pilot.pause()
        assert app.game is not None and app.episode == 1
        await hold_key(app, clock, pilot, 3.1)
        await release_key(app, clock, pilot)
        await tick(app, clock, pilot, 1.1)
        assert app.query_one("#score").value == "-10"
        await pilot.press("enter")
        assert app.episode == 2 and app.game.stage == BUTTON


async def test_view_mode_shows_a_simulated_participants_status():
    clock = FakeClock()
    app = GameApp(TaskSettings(), clock=clock, mode=VIEW, tick_s=3600)
    async with app.run_test(size=SIZE) as pilot:
        app.show_status(TaskStatus(BUTTON, True, 0.0, False), episode=4, hold_fraction=0.5)
        await tick(app, clock, pilot, 0.1)
        assert cue(app) == "● TRACKING" and bar(app).fraction == 0.5
        assert app.field.ghost is not None
        app.show_status(TaskStatus(RUNNING, False, 0.4, False), episode=4, time_left=15.0)
        await tick(app, clock, pilot, 0.1)
        assert cue(app) == "○ NOT TRACKING 0.4 s"
        # between two updates the red bar runs on with the game's own clock
        assert bar(app).colour == "red" and bar(app).label.strip() == "14.9 s"
        # input does not play in view mode
        await pilot.press("space")
        assert app.sent == []
        app.show_result(4, "success", 25.0)
        await pilot.pause()
        assert app.query_one("#score").value == "+25"


async def test_refreshing_the_screen_before_the_app_runs_or_after_it_exits_draws_nothing():
    # the guard once asked App.is_mounted, a method (always true), so it never guarded
    app = GameApp(TaskSettings(), clock=FakeClock(), tick_s=3600)
    app.refresh_screen()
    async with app.run_test(size=SIZE) as pilot:
        await pilot.pause()
    app.step()
    app.refresh_screen()
