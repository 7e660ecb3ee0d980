"""How the game screen looks: its style sheet and the painter that draws the app's state.

`GamePainter.refresh` puts the task's stage onto the widgets (the asteroid field, the tracking
cue, the hint line, the bar), from the game itself in play mode or from a simulated human's
last status in view mode (`view_state`); `result_card` fills the result overlay. The app
(tui/game.py) owns the state and the input; this module only reads it.
"""

from __future__ import annotations

import math
from typing import TYPE_CHECKING

from textual.app import ComposeResult
from textual.containers import Center, Horizontal, Middle
from textual.widget import Widget
from textual.widgets import Digits, Static

from colearn_cli.core.asteroid import Point
from colearn_cli.core.signals import BUTTON, DONE, RUNNING, TaskStatus
from colearn_cli.game.protocol import VIEW
from colearn_cli.tui.game_widgets import MOUSE, AsteroidField, Bar, format_score

if TYPE_CHECKING:
    from colearn_cli.tui.game import GameApp

# What the participant reads; one line each.
HINT_HOLD = "Hold {key} until the bar is full, then let go. Keep the mouse on the asteroid."
HINT_RUN = "Keep the mouse on the asteroid. The robot hands you the object."
HINT_FAILED = "Asteroid lost!"
HINT_WAIT = "Waiting for the next episode..."
HINT_VIEW_HOLD = "The simulated participant holds the button until the bar is full."
HINT_VIEW_RUN = "The simulated participant tracks the asteroid; the robot hands the object over."

GAME_CSS = """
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


def compose_game() -> ComposeResult:
    """The screen's widgets: the top line (episode, tracking cue), the field, the hint, the bar,
    the result overlay and the notice banner."""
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


class GamePainter:
    """Draws a GameApp's state onto its widgets; holds no state of its own but what is shown."""

    def __init__(self, app: GameApp) -> None:
        self.app = app

    @property
    def hold_name(self) -> str:
        key = self.app.settings.hold_key
        return "the mouse button" if key == MOUSE else key.upper()

    def result_card(self, outcome: str, score: float) -> None:
        """The result overlay: the outcome, the shared score large, what comes next."""
        app = self.app
        outcome_w = app.query_one("#outcome", Static)
        score_w = app.query_one("#score", Digits)
        for w in (outcome_w, score_w):
            w.set_classes("success" if outcome == "success" else "failure")
        if outcome == "aborted":
            outcome_w.update("Episode aborted")
            score_w.update("")
        else:
            outcome_w.update("Handover done!" if outcome == "success" else "Episode failed")
            score_w.update(format_score(score))
            app.sound.play(app, outcome == "success")
        app.query_one("#after", Static).update(
            "Press Enter for another practice round"
            if app.practice
            else "The next episode starts soon"
        )
        app.query_one("#result").add_class("shown")

    def notice(self, text: str | None) -> None:
        """The banner across the top (link lost, paused); None hides it."""
        app = self.app
        notice = app.query_one("#notice", Static)
        if text:
            notice.update(text)
            notice.add_class("shown")
        else:
            notice.remove_class("shown")

    def view_state(self) -> tuple[str, bool, float, float]:
        """(stage, tracking, hold fraction, seconds left) as the screen shows them now."""
        app = self.app
        task = app.game
        t = app.clock()
        if task is None:
            return ("idle", False, 0.0, app.settings.episode_seconds)
        if app.mode == VIEW and app._view and task.stage != DONE:
            status: TaskStatus = app._view["status"]
            hold = app._view.get("hold_fraction")
            left = app._view.get("time_left")
            if hold is None:
                hold = 1.0 if status.stage != BUTTON else 0.0
            if left is None:
                left = app.settings.episode_seconds
            elif status.stage == RUNNING and not status.failed:
                # between two updates the red bar runs on (a simulated world reports at events)
                left = max(0.0, left - (t - app._view["at"]))
            stage = "failed" if status.failed else status.stage
            return (stage, status.tracking, hold, left)
        stage = "failed" if task.failed_at is not None and task.stage != DONE else task.stage
        return (stage, task.judge.tracking, task.hold_fraction(t), task.time_left(t))

    def refresh(self) -> None:
        """Draw the app's state: the field, the cue, the hint, the bar (a no-op unless running)."""
        app = self.app
        if not app.is_running:
            return
        field = app.field
        cue = app.query_one("#cue", Static)
        hint = app.query_one("#hint", Static)
        bar = app.query_one("#bar", Bar)
        episode = app.query_one("#episode", Static)
        stage, tracking, hold, left = self.view_state()
        task = app.game
        t = app.clock()
        field.radius = app.settings.track_radius
        if task is None:
            field.asteroid = None
            self._put(
                episode,
                "colearn · "
                + ("watching a simulated participant" if app.mode == VIEW else "asteroid game"),
            )
            self._put(cue, "")
            self._set_classes(cue, "")
            self._put(hint, HINT_WAIT)
            bar.colour, bar.fraction, bar.label = "grey23", 0.0, ""
            field.refresh()
            return
        field.asteroid = task.asteroid(t)
        field.tracking = tracking
        field.ghost = self.ghost(t) if app.mode == VIEW else None
        who = "Simulated participant · " if app.mode == VIEW else ""
        self._put(episode, f"{who}Episode {app.episode}")
        if stage == DONE:
            self._put(cue, "")
            self._set_classes(cue, "")
        else:
            lost = "" if tracking else self.lost_text(t)
            self._put(cue, "● TRACKING" if tracking else f"○ NOT TRACKING{lost}")
            self._set_classes(cue, "tracking" if tracking else "lost")
        if stage == BUTTON:
            self._put(
                hint, HINT_VIEW_HOLD if app.mode == VIEW else HINT_HOLD.format(key=self.hold_name)
            )
            bar.colour, bar.fraction = "blue", hold
            bar.label = "hold" if hold < 1.0 else "full: let go!"
        elif stage in (RUNNING, "failed"):
            running_hint = HINT_VIEW_RUN if app.mode == VIEW else HINT_RUN
            self._put(hint, running_hint if stage == RUNNING else HINT_FAILED)
            bar.colour, bar.fraction = "red", left / max(1e-9, app.settings.episode_seconds)
            bar.label = f"{left:4.1f} s"
        else:
            self._put(hint, "Press Enter for another practice round" if app.practice else HINT_WAIT)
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

    def lost_text(self, t: float) -> str:
        app = self.app
        if app.mode == VIEW and app._view:
            return f" {app._view['status'].lost_for_s:.1f} s"
        task = app.game
        if task is None:
            return ""
        return f" {task.status(t).lost_for_s:.1f} s"

    def ghost(self, t: float) -> Point | None:
        """Where the simulated participant's pointer is drawn: on the asteroid while
        tracking, drifting off it while not."""
        app = self.app
        if not app._view or app.game is None:
            return None
        status: TaskStatus = app._view["status"]
        ax, ay = app.game.asteroid(t)
        if status.tracking:
            wobble = 0.3 * app.settings.track_radius
            return (ax + wobble * math.sin(3.1 * t), ay + wobble * math.cos(2.3 * t))
        off = app.settings.track_radius * (1.5 + 2.0 * status.lost_for_s)
        return (min(1.0, max(0.0, ax + off)), min(1.0, max(0.0, ay + 0.5 * off)))
