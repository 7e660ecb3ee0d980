"""The participant's screen: the asteroid game (Textual), played live or watched in view mode.

Play mode: the participant tracks the asteroid with the mouse and holds the button (a key, or
a mouse button) until the loading bar is full; the game judges the task (core/asteroid.py)
and reports every task event to the runner through a GameClient. View mode (`--game-view`):
the same screen, driven through `show_status()` by a simulated human's task status.
`make_game_app` is the one factory the CLI and the tests use. The widgets are in
tui/game_widgets.py, the drawing of the app's state in tui/game_paint.py.
"""

from __future__ import annotations

import time
from collections.abc import Callable
from typing import Any

from textual import events
from textual.app import App, ComposeResult

from colearn_cli.core.asteroid import (
    TIME_UP,
    KeyRepeatHold,
    Point,
    SecondaryTask,
    TaskEvent,
    TaskSettings,
)
from colearn_cli.core.signals import DONE, TaskStatus
from colearn_cli.game import protocol as wire
from colearn_cli.game.link import GameClient
from colearn_cli.game.protocol import PLAY, VIEW, Message, Violation
from colearn_cli.tui.game_paint import (
    GAME_CSS,
    HINT_FAILED,
    HINT_HOLD,
    HINT_RUN,
    HINT_VIEW_HOLD,
    HINT_VIEW_RUN,
    HINT_WAIT,
    GamePainter,
    compose_game,
)
from colearn_cli.tui.game_widgets import (
    BODY_RADIUS,
    CELL_ASPECT,
    MOUSE,
    AsteroidField,
    Bar,
    ResultSound,
    field_aspect,
    format_score,
)

__all__ = [
    "BODY_RADIUS",
    "CELL_ASPECT",
    "HINT_FAILED",
    "HINT_HOLD",
    "HINT_RUN",
    "HINT_VIEW_HOLD",
    "HINT_VIEW_RUN",
    "HINT_WAIT",
    "MOUSE",
    "AsteroidField",
    "Bar",
    "GameApp",
    "ResultSound",
    "field_aspect",
    "format_score",
    "make_game_app",
]


class GameApp(App[None]):
    """The asteroid game on the participant's terminal."""

    TITLE = "colearn game"
    CSS = GAME_CSS

    def __init__(
        self,
        settings: TaskSettings,
        *,
        mode: str = PLAY,
        client_factory: Callable[[GameApp], GameClient] | None = None,
        practice: bool = False,
        clock: Callable[[], float] = time.monotonic,
        sound: ResultSound | None = None,
        tick_s: float = 1 / 30,
        seed: int = 1,
    ) -> None:
        super().__init__()
        self.settings = settings
        self.mode = mode
        self.practice = practice
        self.clock = clock
        self.sound = sound or ResultSound()
        self.tick_s = tick_s
        self.practice_seed = seed
        self.game: SecondaryTask | None = None
        self.episode: int | None = None
        self.key = KeyRepeatHold()
        self.paused = False
        self.link = "local" if client_factory is None else "connecting"
        self.client: GameClient | None = client_factory(self) if client_factory else None
        self.sent: list[TaskEvent] = []  # every task event, in order (what went to the runner)
        self.violations: list[Violation] = []
        self.result: tuple[str, float] | None = None
        self._view: dict[str, Any] = {}
        self.painter = GamePainter(self)

    # -- layout ---------------------------------------------------------------------
    def compose(self) -> ComposeResult:
        yield from compose_game()

    def on_mount(self) -> None:
        self.set_interval(self.tick_s, self.step)
        if self.client is not None:
            self.run_worker(self.client.run(), name="game-link", exclusive=True)
            self._notice(f"Connecting to the runner at {self.client.host}:{self.client.port}...")
        elif self.practice:
            self.call_after_refresh(self.begin_episode, 1, self.practice_seed)
        self.refresh_screen()

    @property
    def field(self) -> AsteroidField:
        return self.query_one("#field", AsteroidField)

    # -- what the runner (or a feed) says -----------------------------------------------
    def begin_episode(self, episode: int, seed: int) -> None:
        """A new episode: the asteroid starts on its seeded path, the button stage begins."""
        self.episode = episode
        self.result = None
        self.key = KeyRepeatHold()
        self.game = SecondaryTask(self.settings, seed, aspect=self.field.aspect)
        now = self.clock()
        self.game.begin(now)
        self._view = {}
        if self._pointer is not None and self.mode == PLAY:
            self._emit(self.game.move(now, self._pointer))
        self.query_one("#result").remove_class("shown")
        self.refresh_screen()

    def show_result(self, episode: int, outcome: str, score: float) -> None:
        """The shared score, large, with a sound; the screen stays until the next episode."""
        if self.game is not None and episode == self.episode:
            self.game.finish(outcome, score)
        self.result = (outcome, score)
        self.painter.result_card(outcome, score)
        self.refresh_screen()

    def show_status(
        self,
        status: TaskStatus,
        *,
        episode: int,
        hold_fraction: float | None = None,
        time_left: float | None = None,
    ) -> None:
        """View mode: show a simulated human's task status (the same screen, no input)."""
        if episode != self.episode or self.game is None:
            self.begin_episode(episode, episode)
        self._view = {
            "status": status,
            "hold_fraction": hold_fraction,
            "time_left": time_left,
            "at": self.clock(),
        }
        self.refresh_screen()

    def pause(self, reason: str = "") -> None:
        self.paused = True
        self._notice("Paused by the experimenter" + (f": {reason}" if reason else ""))

    def resume(self) -> None:
        self.paused = False
        self._notice(None)

    def on_wire(self, msg: Message) -> None:
        """A valid, in-order message from the runner."""
        if msg.type == wire.HELLO:
            settings = msg.get("settings")
            if isinstance(settings, dict):
                try:
                    self.settings = TaskSettings.from_mapping(
                        {**self.settings.as_dict(), **settings}
                    )
                except TypeError:
                    pass
        elif msg.type == wire.EPISODE_START:
            self.begin_episode(msg["episode"], msg["seed"])
        elif msg.type == wire.EPISODE_RESULT:
            self.show_result(msg["episode"], msg["outcome"], msg["score"])
        elif msg.type == wire.TASK_STATUS and self.mode == VIEW:
            status = TaskStatus(msg["stage"], msg["tracking"], msg["lost_for_s"], msg["failed"])
            self.show_status(
                status,
                episode=msg["episode"],
                hold_fraction=msg.get("hold_fraction"),
                time_left=msg.get("time_left"),
            )
        elif msg.type == wire.PAUSE:
            self.pause(msg.get("reason", ""))
        elif msg.type == wire.RESUME:
            self.resume()

    def on_link(self, state: str, detail: str) -> None:
        self.link = state
        if state == "connected":
            self._notice(None if not self.paused else "Paused by the experimenter")
        else:
            if self.game is not None and self.game.stage != DONE:
                self.game = None  # that episode is gone with the link; the runner aborts it
                self.episode = None
            self._notice(
                f"Runner not connected: {detail}"
                if state == "disconnected"
                else f"Connecting to {detail}..."
            )
        self.refresh_screen()

    def on_violation(self, violation: Violation) -> None:
        self.violations.append(violation)

    def on_resize(self, event: events.Resize) -> None:
        # the judge measures in the field's current proportions, as the ring is drawn
        if self.game is not None:
            self.call_after_refresh(self._match_aspect)

    def _match_aspect(self) -> None:
        if self.game is not None:
            self.game.judge.aspect = self.field.aspect

    # -- input ----------------------------------------------------------------------
    _pointer: Point | None = None

    def on_mouse_move(self, event: events.MouseMove) -> None:
        self._pointer_at(event.screen_x, event.screen_y)

    def on_mouse_down(self, event: events.MouseDown) -> None:
        self._pointer_at(event.screen_x, event.screen_y)
        if self.settings.hold_key == MOUSE and self._playing:
            self.capture_mouse(self.screen)
            self._emit(self.game.press(self.clock()))  # type: ignore[union-attr]

    def on_mouse_up(self, event: events.MouseUp) -> None:
        self._pointer_at(event.screen_x, event.screen_y)
        if self.settings.hold_key == MOUSE and self._playing:
            self.capture_mouse(None)
            self._emit(self.game.release(self.clock()))  # type: ignore[union-attr]

    def on_key(self, event: events.Key) -> None:
        if self.settings.hold_key != MOUSE and event.key == self.settings.hold_key:
            event.stop()
            if not self._playing:
                return
            t = self.clock()
            if self.key.press(t):
                self._emit(self.game.press(t))  # type: ignore[union-attr]
        elif (
            event.key in ("enter", "n")
            and self.practice
            and self.game is not None
            and self.game.stage == DONE
        ):
            self.begin_episode((self.episode or 0) + 1, (self.practice_seed + (self.episode or 0)))
        elif event.key in ("q", "ctrl+q") and (self.client is None or self.practice):
            self.exit()

    @property
    def _playing(self) -> bool:
        return (
            self.mode == PLAY
            and self.game is not None
            and not self.paused
            and self.game.stage != DONE
        )

    def _pointer_at(self, screen_x: int, screen_y: int) -> None:
        region = self.field.region
        w, h = max(2, region.width), max(2, region.height)
        self._pointer = ((screen_x - region.x) / (w - 1), (screen_y - region.y) / (h - 1))
        if self.mode == PLAY and self.game is not None:
            self._emit(self.game.move(self.clock(), self._pointer))
        self.refresh_screen()

    # -- time -----------------------------------------------------------------------
    def step(self) -> None:
        """One frame: the key's auto-repeat, the grace period, the clock; then redraw."""
        task = self.game
        if task is not None and self.mode == PLAY and not self.paused:
            t = self.clock()
            released = self.key.released(t)
            if released is not None:
                self._emit(task.release(released))
            self._emit(task.tick(t))
        self.refresh_screen()

    def _emit(self, task_events: list[TaskEvent]) -> None:
        for ev in task_events:
            self.sent.append(ev)
            if ev.kind == TIME_UP:
                if self.practice and self.game is not None and self.game.stage != DONE:
                    self.show_result(self.episode or 0, "failure", self.game.local_score(ev.t))
                continue  # the runner's episode clock decides; the game only shows 0
            if self.client is not None and self.episode is not None:
                self.client.send(ev.kind, t_mono=ev.t, episode=self.episode, **ev.data)
            if ev.kind == wire.TASK_FAILED and self.practice and self.game is not None:
                self.show_result(self.episode or 0, "failure", self.game.local_score(ev.t))

    # -- drawing (tui/game_paint.py) ----------------------------------------------------
    def _notice(self, text: str | None) -> None:
        self.painter.notice(text)

    def view_state(self) -> tuple[str, bool, float, float]:
        """(stage, tracking, hold fraction, seconds left) as the screen shows them now."""
        return self.painter.view_state()

    def refresh_screen(self) -> None:
        self.painter.refresh()


def make_game_app(
    settings: TaskSettings | Any,
    *,
    connect: tuple[str, int] | None = None,
    mode: str = PLAY,
    practice: bool = False,
    clock: Callable[[], float] = time.monotonic,
    wall: Callable[[], float] = time.time,
    sound: str = "bell",
    retry_s: float = 1.0,
    seed: int = 1,
) -> GameApp:
    """The game app, wired for the CLI and the tests alike."""
    task_settings = (
        settings if isinstance(settings, TaskSettings) else TaskSettings.from_mapping(settings)
    )
    factory = None
    if connect is not None:
        host, port = connect

        def factory(app: GameApp) -> GameClient:
            return GameClient(
                host,
                port,
                on_message=app.on_wire,
                on_link=app.on_link,
                mode=mode,
                mono=clock,
                wall=wall,
                retry_s=retry_s,
                on_violation=app.on_violation,
            )

    return GameApp(
        task_settings,
        mode=mode,
        client_factory=factory,
        practice=practice,
        clock=clock,
        sound=ResultSound(sound),
        seed=seed,
    )
