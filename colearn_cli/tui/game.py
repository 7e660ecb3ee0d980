"""The participant's screen: the asteroid game (Textual), played live or watched in view mode.

Play mode: the participant tracks the asteroid with the mouse and holds the button (a key, or
a mouse button) until the loading bar is full; the game judges the task (core/asteroid.py)
and reports every task event to the runner through a GameClient. View mode (`--game-view`):
the same screen, driven through `show_status()` by a simulated human's task status.
`make_game_app` is the one factory the CLI and the tests use.
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable
from typing import Any

from rich.text import Text
from textual import events
from textual.app import App, ComposeResult
from textual.containers import Center, Horizontal, Middle
from textual.reactive import reactive
from textual.widget import Widget
from textual.widgets import Digits, Static

from colearn_cli.core.asteroid import (
    TIME_UP,
    KeyRepeatHold,
    Point,
    SecondaryTask,
    TaskEvent,
    TaskSettings,
)
from colearn_cli.core.signals import BUTTON, DONE, RUNNING, TaskStatus
from colearn_cli.game import protocol as wire
from colearn_cli.game.link import GameClient
from colearn_cli.game.protocol import PLAY, VIEW, Message, Violation

#: a terminal cell is about twice as high as it is wide
CELL_ASPECT = 2.0
#: the asteroid's body, in field widths
BODY_RADIUS = 0.03
MOUSE = "mouse"

# What the participant reads; one line each.
HINT_HOLD = "Hold {key} until the bar is full, then let go. Keep the mouse on the asteroid."
HINT_RUN = "Keep the mouse on the asteroid. The robot hands you the object."
HINT_FAILED = "Asteroid lost!"
HINT_WAIT = "Waiting for the next episode..."
HINT_VIEW_HOLD = "The simulated participant holds the button until the bar is full."
HINT_VIEW_RUN = "The simulated participant tracks the asteroid; the robot hands the object over."


def field_aspect(width: int, height: int) -> float:
    """Physical height / width of a field of `width` x `height` cells."""
    if width < 2 or height < 2:
        return 0.6
    return (height - 1) * CELL_ASPECT / (width - 1)


def format_score(score: float) -> str:
    """The score as the result screen shows it: +22, -10, +21.4."""
    if abs(score - round(score)) < 0.05:
        return f"{round(score):+d}"
    return f"{score:+.1f}"


class ResultSound:
    """The result's sound: the terminal bell by default, a WAV file if an audio library is there.

    `spec` is "bell", "off", or a path to a .wav file. The WAV plays through `sounddevice`
    (imported only when a WAV is asked for); without it, or on any audio error, the bell rings.
    """

    def __init__(self, spec: str = "bell") -> None:
        self.spec = spec
        self.played: list[str] = []  # what was played, for tests and the log

    def play(self, app: App, success: bool) -> str:
        kind = self._play(app, success)
        self.played.append(kind)
        return kind

    def _play(self, app: App, success: bool) -> str:
        if self.spec == "off":
            return "off"
        if self.spec != "bell":
            try:
                self._play_wav(self.spec)
                return "wav"
            except Exception:
                pass
        app.bell()
        return "bell"

    @staticmethod
    def _play_wav(path: str) -> None:
        import wave

        import numpy as np
        import sounddevice  # optional; only needed for WAV sounds

        with wave.open(path, "rb") as w:
            frames = w.readframes(w.getnframes())
            dtype = {1: np.uint8, 2: np.int16, 4: np.int32}[w.getsampwidth()]
            data = np.frombuffer(frames, dtype=dtype).reshape(-1, w.getnchannels())
            sounddevice.play(data, w.getframerate())


class AsteroidField(Widget):
    """The playing field: the asteroid, the tracking ring around it, the simulated pointer."""

    DEFAULT_CSS = """
    AsteroidField { height: 1fr; width: 1fr; background: $surface; }
    """

    def __init__(self, **kw: Any) -> None:
        super().__init__(**kw)
        self.asteroid: Point | None = None
        self.tracking = False
        self.radius = 0.08
        self.ghost: Point | None = None  # the simulated human's pointer in view mode

    def cell_of(self, p: Point) -> tuple[int, int]:
        """The cell (column, row) of a normalised point."""
        w, h = self.size.width, self.size.height
        return (round(p[0] * (w - 1)), round(p[1] * (h - 1)))

    def point_of(self, col: int, row: int) -> Point:
        w, h = max(2, self.size.width), max(2, self.size.height)
        return (col / (w - 1), row / (h - 1))

    @property
    def aspect(self) -> float:
        return field_aspect(self.size.width, self.size.height)

    def render(self) -> Text:
        w, h = self.size.width, self.size.height
        text = Text(no_wrap=True, overflow="crop")
        if w < 2 or h < 2:
            return text
        aspect = self.aspect
        a = self.asteroid
        ring_style = "bold green" if self.tracking else "bold red"
        body_style = "bold yellow" if self.tracking else "bold red"
        half_w = 0.5 / (w - 1)  # half a cell, in field widths
        half_h = 0.5 / (h - 1) * aspect
        ghost = self.cell_of(self.ghost) if self.ghost is not None else None
        for row in range(h):
            dy = (row / (h - 1) - a[1]) * aspect if a is not None else 1.0
            if a is None or abs(dy) > self.radius + 2 * half_h:
                line = [" "] * w
                if ghost is not None and ghost[1] == row and 0 <= ghost[0] < w:
                    line[ghost[0]] = "+"
                text.append("".join(line) + ("\n" if row < h - 1 else ""))
                continue
            for col in range(w):
                dx = col / (w - 1) - a[0]
                d = math.hypot(dx, dy)
                # how far the circle may pass from the cell's centre and still cross the cell
                tol = (abs(dx) * half_w + abs(dy) * half_h) / d if d > 0 else half_w
                if ghost == (col, row):
                    text.append("+", "bold cyan")
                elif d <= BODY_RADIUS + 0.5 * tol:
                    text.append("█", body_style)
                elif abs(d - self.radius) <= tol:
                    text.append("·", ring_style)
                else:
                    text.append(" ")
            if row < h - 1:
                text.append("\n")
        return text


class Bar(Static):
    """A one-line bar: the loading bar (blue) or the episode countdown (red)."""

    fraction: reactive[float] = reactive(0.0)
    label: reactive[str] = reactive("")
    colour: reactive[str] = reactive("blue")

    def render(self) -> Text:
        width = max(1, self.size.width)
        filled = int(round(self.fraction * width))
        label = f" {self.label} " if self.label else ""
        cells = list(label.center(width)[:width])
        text = Text(no_wrap=True)
        for i, ch in enumerate(cells):
            text.append(ch, f"bold white on {self.colour}" if i < filled else "white on grey23")
        return text


class GameApp(App[None]):
    """The asteroid game on the participant's terminal."""

    TITLE = "colearn game"
    CSS = """
    Screen { layers: base overlay; }
    #top { height: 1; background: $panel; }
    #episode { width: 1fr; padding: 0 1; }
    #cue { width: auto; padding: 0 1; text-style: bold; }
    #cue.tracking { background: green; color: white; }
    #cue.lost { background: red; color: white; }
    #hint { height: 1; padding: 0 1; color: $text-muted; }
    #bar { height: 1; }
    #result { layer: overlay; width: 100%; height: 100%; display: none; background: $background 85%; }
    #result.shown { display: block; }
    #outcome { width: auto; text-style: bold; }
    #score { width: auto; }
    #after { width: auto; color: $text-muted; margin-top: 1; }
    #score.success, #outcome.success { color: green; }
    #score.failure, #outcome.failure { color: red; }
    #notice { layer: overlay; dock: top; offset-y: 2; width: 100%; height: 3; display: none;
              content-align: center middle; background: $warning 70%; color: $text; text-style: bold; }
    #notice.shown { display: block; }
    """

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

    # -- layout ---------------------------------------------------------------------
    def compose(self) -> ComposeResult:
        with Horizontal(id="top"):
            yield Static("", id="episode")
            yield Static("", id="cue")
        yield AsteroidField(id="field")
        yield Static("", id="hint")
        yield Bar(id="bar")
        with Middle(id="result"):
            with Center():
                yield Static("", id="outcome")
            with Center():
                yield Digits("", id="score")
            with Center():
                yield Static("", id="after")
        yield Static("", id="notice")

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

    @property
    def hold_name(self) -> str:
        key = self.settings.hold_key
        return "the mouse button" if key == MOUSE else key.upper()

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
        outcome_w = self.query_one("#outcome", Static)
        score_w = self.query_one("#score", Digits)
        for w in (outcome_w, score_w):
            w.set_classes("success" if outcome == "success" else "failure")
        if outcome == "aborted":
            outcome_w.update("Episode aborted")
            score_w.update("")
        else:
            outcome_w.update("Handover done!" if outcome == "success" else "Episode failed")
            score_w.update(format_score(score))
            self.sound.play(self, outcome == "success")
        self.query_one("#after", Static).update(
            "Press Enter for another practice round"
            if self.practice
            else "The next episode starts soon"
        )
        self.query_one("#result").add_class("shown")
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

    # -- drawing --------------------------------------------------------------------
    def _notice(self, text: str | None) -> None:
        notice = self.query_one("#notice", Static)
        if text:
            notice.update(text)
            notice.add_class("shown")
        else:
            notice.remove_class("shown")

    def view_state(self) -> tuple[str, bool, float, float]:
        """(stage, tracking, hold fraction, seconds left) as the screen shows them now."""
        task = self.game
        t = self.clock()
        if task is None:
            return ("idle", False, 0.0, self.settings.episode_seconds)
        if self.mode == VIEW and self._view and task.stage != DONE:
            status: TaskStatus = self._view["status"]
            hold = self._view.get("hold_fraction")
            left = self._view.get("time_left")
            if hold is None:
                hold = 1.0 if status.stage != BUTTON else 0.0
            if left is None:
                left = self.settings.episode_seconds
            elif status.stage == RUNNING and not status.failed:
                # between two updates the red bar runs on (a simulated world reports at events)
                left = max(0.0, left - (t - self._view["at"]))
            stage = "failed" if status.failed else status.stage
            return (stage, status.tracking, hold, left)
        stage = "failed" if task.failed_at is not None and task.stage != DONE else task.stage
        return (stage, task.judge.tracking, task.hold_fraction(t), task.time_left(t))

    def refresh_screen(self) -> None:
        if not self.is_mounted:
            return
        field = self.field
        cue = self.query_one("#cue", Static)
        hint = self.query_one("#hint", Static)
        bar = self.query_one("#bar", Bar)
        episode = self.query_one("#episode", Static)
        stage, tracking, hold, left = self.view_state()
        task = self.game
        t = self.clock()
        field.radius = self.settings.track_radius
        if task is None:
            field.asteroid = None
            self._put(
                episode,
                "colearn · "
                + ("watching a simulated participant" if self.mode == VIEW else "asteroid game"),
            )
            self._put(cue, "")
            self._set_classes(cue, "")
            self._put(hint, HINT_WAIT)
            bar.colour, bar.fraction, bar.label = "grey23", 0.0, ""
            field.refresh()
            return
        field.asteroid = task.asteroid(t)
        field.tracking = tracking
        field.ghost = self._ghost(t) if self.mode == VIEW else None
        who = "Simulated participant · " if self.mode == VIEW else ""
        self._put(episode, f"{who}Episode {self.episode}")
        if stage == DONE:
            self._put(cue, "")
            self._set_classes(cue, "")
        else:
            lost = "" if tracking else self._lost_text(t)
            self._put(cue, "● TRACKING" if tracking else f"○ NOT TRACKING{lost}")
            self._set_classes(cue, "tracking" if tracking else "lost")
        if stage == BUTTON:
            self._put(
                hint, HINT_VIEW_HOLD if self.mode == VIEW else HINT_HOLD.format(key=self.hold_name)
            )
            bar.colour, bar.fraction = "blue", hold
            bar.label = "hold" if hold < 1.0 else "full: let go!"
        elif stage in (RUNNING, "failed"):
            running_hint = HINT_VIEW_RUN if self.mode == VIEW else HINT_RUN
            self._put(hint, running_hint if stage == RUNNING else HINT_FAILED)
            bar.colour, bar.fraction = "red", left / max(1e-9, self.settings.episode_seconds)
            bar.label = f"{left:4.1f} s"
        else:
            self._put(
                hint, "Press Enter for another practice round" if self.practice else HINT_WAIT
            )
            bar.colour, bar.fraction, bar.label = "grey23", 0.0, ""
        field.refresh()

    @staticmethod
    def _put(widget: Static, text: str) -> None:
        """Update a line only when it changes: an update costs a layout pass."""
        if getattr(widget, "_shown", None) != text:
            widget._shown = text  # type: ignore[attr-defined]
            widget.update(text)

    @staticmethod
    def _set_classes(widget: Widget, classes: str) -> None:
        if getattr(widget, "_shown_classes", None) != classes:
            widget._shown_classes = classes  # type: ignore[attr-defined]
            widget.set_classes(classes)

    def _lost_text(self, t: float) -> str:
        if self.mode == VIEW and self._view:
            return f" {self._view['status'].lost_for_s:.1f} s"
        task = self.game
        if task is None:
            return ""
        return f" {task.status(t).lost_for_s:.1f} s"

    def _ghost(self, t: float) -> Point | None:
        """Where the simulated participant's pointer is drawn: on the asteroid while
        tracking, drifting off it while not."""
        if not self._view or self.game is None:
            return None
        status: TaskStatus = self._view["status"]
        ax, ay = self.game.asteroid(t)
        if status.tracking:
            wobble = 0.3 * self.settings.track_radius
            return (ax + wobble * math.sin(3.1 * t), ay + wobble * math.cos(2.3 * t))
        off = self.settings.track_radius * (1.5 + 2.0 * status.lost_for_s)
        return (min(1.0, max(0.0, ax + off)), min(1.0, max(0.0, ay + 0.5 * off)))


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
