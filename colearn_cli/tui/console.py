"""The experimenter's console: one Textual app that runs a live participant through every set.

The Study runs in a thread worker; the runner's events arrive as Message dataclasses
(tui/messages.py) posted without waiting, so the console never holds the study loop back.
The console keeps what the run is doing now and hands each panel (tui/panels/) what it shows.
Every key acts through a LiveRun method that returns at once (tui/console_keys.py). Between sets
the questionnaire screen for that set is pushed (after the last set, the interview screen too;
tui/between_sets.py); the study thread waits for them on `LiveRun.between_done`.

`make_console(run)` is the one factory: `colearn run`, the tests and the benchmark build the
app through it.
"""

from __future__ import annotations

import time
from typing import Any

import numpy as np
from textual import on, work
from textual.app import App, ComposeResult
from textual.containers import Horizontal, Vertical
from textual.css.query import NoMatches
from textual.widgets import Footer

from colearn_cli.live.runner import WAITING, LiveRun
from colearn_cli.tui import messages as m
from colearn_cli.tui.between_sets import show_between_sets
from colearn_cli.tui.console_keys import BINDINGS, ConsoleKeys
from colearn_cli.tui.dialogs import ConfirmQuit, NoteScreen, OverrideScreen, PlaceholderScreen
from colearn_cli.tui.panels.episode import EpisodePanel
from colearn_cli.tui.panels.keyboard import KeyboardPanel
from colearn_cli.tui.panels.log import EpisodeLog
from colearn_cli.tui.panels.now import NowPanel
from colearn_cli.tui.panels.perf import PerfSummary
from colearn_cli.tui.panels.preference import PreferencePlot
from colearn_cli.tui.panels.qtables import QTables
from colearn_cli.tui.panels.robot import RobotPanel
from colearn_cli.tui.panels.set_clock import SetClock
from colearn_cli.tui.panels.status import StatusLine

__all__ = [
    "ConfirmQuit",
    "ConsoleApp",
    "NoteScreen",
    "OverrideScreen",
    "PlaceholderScreen",
    "make_console",
]


class ConsoleApp(ConsoleKeys, App[None]):
    """The experimenter's console for one LiveRun."""

    TITLE = "colearn run"
    BINDINGS = BINDINGS
    CSS = """
    #top { height: 5; }
    #bottom { height: 1fr; }
    #side { width: 2fr; }
    """

    def __init__(self, run: LiveRun, *, tick_s: float = 0.05) -> None:
        super().__init__()
        self.live = run
        self.tick_s = tick_s
        self.keyboard = getattr(run.human, "name", None) == "keyboard"
        self.real_robot = run.opts.world == "ros"
        self._watchdog_shown: str | None = None
        self.rows: list[dict[str, Any]] = []
        self.q: np.ndarray = run.agent.q.copy()
        self.current: tuple[str, str, str] | None = None
        self.phase: str | None = None
        self.observation: dict[str, bool] = {}
        self.last_action: str | None = None
        self.explored: bool | None = None
        self.epsilon = run.agent.epsilon
        self.episode: int | None = None
        self.set_index = run.start_set
        self.stage: str | None = None
        self.last_score: float | None = None
        self.finished = False
        self.ended = False
        self.error: str | None = None
        self.zero_shown_at: float | None = None  # when the set clock first showed 00:00 (bench)
        #: (what, seconds from the study thread's event to the first screen refresh showing it)
        self.latencies: list[tuple[str, float]] = []

    # -- layout -----------------------------------------------------------------------------
    def compose(self) -> ComposeResult:
        yield StatusLine("", id="status")
        with Horizontal(id="top"):
            yield SetClock(id="setclock-box")
            yield EpisodePanel("", id="episode-box")
        yield NowPanel("", id="now")
        yield QTables(self.live.agent, id="qtables")
        if self.keyboard:
            yield KeyboardPanel("", id="keyboard")
        if self.real_robot:
            yield RobotPanel("", id="robot")
        with Horizontal(id="bottom"):
            yield EpisodeLog(id="log")
            with Vertical(id="side"):
                yield PerfSummary("", id="perf")
                yield PreferencePlot(id="pref")
        yield Footer()

    def on_mount(self) -> None:
        self.live.listener = self._listen
        self.live.after_set = self._after_set
        for r in self.live.ops.episodes_with_overrides(self.live.pid):
            self._add_row({**r, "steps": r["n_steps"]})  # a resumed run shows its history
        if self.live.recovered is not None:
            self.notify(
                f"episode {self.live.recovered} was cut off when the last run ended; it is stored as aborted",
                title="resumed",
                timeout=15,
            )
        self._draw_all()
        self.set_interval(self.tick_s, self._tick)
        self._study()

    def on_unmount(self) -> None:
        # however the app ends, the study thread must not be left waiting for it
        self.live.shutdown()

    # -- the study thread -------------------------------------------------------------------
    def _listen(self, kind: str, payload: dict[str, Any]) -> None:
        """Called in the study thread: wrap and post, never wait."""
        msg = m.to_message(kind, payload)
        if msg is not None:
            self.post_message(msg)

    def _after_set(self, set_index: int, last: bool) -> None:
        """In the study thread: the boundary screens run in the console; wait until done."""
        self.live.between_done.wait()

    @work(thread=True, exclusive=True, name="study")
    def _study(self) -> None:
        try:
            self.live.run()
        except Exception as exc:  # shown on the console; the stored episodes are safe
            self.post_message(
                m.RunEnded(
                    mono=time.monotonic(), finished=False, error=f"{type(exc).__name__}: {exc}"
                )
            )

    # -- messages ---------------------------------------------------------------------------
    @on(m.StudyMessage)
    def _study_message(self, msg: m.StudyMessage) -> None:
        try:
            self._handle(msg)
        except NoMatches:  # the console is closing: its widgets are gone
            pass

    def _handle(self, msg: m.StudyMessage) -> None:
        if isinstance(msg, m.SetStarted):
            self.set_index = msg.set_index
        elif isinstance(msg, m.EpisodeBegan):
            self.episode, self.stage = msg.episode, "button"
            self.current, self.phase, self.last_action, self.explored = None, None, None, None
            self.observation = {}
            self._draw_keyboard()  # every episode starts with the hand out of the workspace
        elif isinstance(msg, m.EpisodeClockStarted):
            self.stage = "running"
        elif isinstance(msg, m.Decided):
            self.phase = msg.phase
            self.current = (msg.phase, msg.state_name, msg.action)
            self.last_action, self.explored, self.epsilon = msg.action, msg.explored, msg.epsilon
            self.observation = msg.observation
            if msg.q is not None:
                self.q = msg.q
            self._draw_now()
            self._draw_q()
            self._measure("decision", msg.mono)
        elif isinstance(msg, m.Stepped):
            if msg.q is not None:
                self.q = msg.q  # drawn with the next decision or the stored episode
        elif isinstance(msg, m.EpisodeEnded):
            self.stage, self.last_score = "done", msg.score
            self._ended_mono = msg.mono
            self._measure("episode_end", msg.mono)
        elif isinstance(msg, m.Committed):
            # the log row appears once the episode is stored: its latency counts from the end
            self._measure("log_row", self._ended_mono or msg.mono)
            self._measure("log_row_from_commit", msg.mono)
            self._ended_mono = None
            if msg.q is not None:
                self.q = msg.q
            self.epsilon = msg.row["epsilon_after"]
            self._add_row(msg.row)
            self._draw_q()
            # the log row first; the summary and the plot (the slow part) in the next frame
            self.call_after_refresh(self._quietly, self._draw_perf)
            self.call_after_refresh(self._quietly, self._draw_plot)
        elif isinstance(msg, m.SetBoundary):
            show_between_sets(self, self.live, msg.set_index, msg.last)
        elif isinstance(msg, m.RunEnded):
            self.ended = True
            self.finished = msg.finished
            self.error = msg.error
            if self.error:
                self.notify(self.error, title="the study stopped", severity="error", timeout=30)
            if self._quitting:
                self.exit()
        self._draw_status()
        self._draw_episode()

    _quitting = False
    _ended_mono: float | None = None

    def _measure(self, what: str, emitted: float) -> None:
        if len(self.latencies) < 100_000:
            self.call_after_refresh(
                lambda: self.latencies.append((what, time.monotonic() - emitted))
            )

    # -- drawing: each panel from the state above --------------------------------------------
    def _draw_all(self) -> None:
        self._draw_status()
        self._draw_episode()
        self._draw_now()
        self._draw_q()
        self._draw_perf()
        self._draw_plot()
        self._draw_keyboard()

    def _tick(self) -> None:
        self._quietly(self._draw_clock)
        self._quietly(self._draw_episode)
        if self.real_robot:
            self._quietly(self._draw_robot)

    def _quietly(self, draw: Any) -> None:
        try:
            draw()
        except NoMatches:  # the console is closing: its widgets are gone
            pass

    def _draw_status(self) -> None:
        run = self.live
        self.query_one(StatusLine).show(
            pid=run.pid,
            protocol=run.protocol.name,
            world=run.opts.world,
            human=getattr(run.human, "name", None) or "person",
            state=run.state,
            watchdog_cause=run.watchdog_cause,
            ended=self.ended,
            finished=self.finished,
            error=self.error,
        )

    def _draw_clock(self) -> None:
        text = self.query_one(SetClock).show(
            self.set_index, self.live.protocol.sets, self.live.set_left()
        )
        if text == "00:00" and self.zero_shown_at is None and self.live.state != WAITING:
            self.call_after_refresh(self._zero_shown)

    def _zero_shown(self) -> None:
        if self.zero_shown_at is None:
            self.zero_shown_at = time.monotonic()

    def _draw_episode(self) -> None:
        used, length = self.live.episode_clock()
        self.query_one(EpisodePanel).show(
            episode=self.episode,
            phase=self.phase,
            stage=self.stage,
            score=self.last_score,
            used=used,
            length=length,
        )

    def _draw_now(self) -> None:
        self.query_one(NowPanel).show(
            observation=self.observation,
            last_action=self.last_action,
            explored=self.explored,
            epsilon=self.epsilon,
        )

    def _draw_q(self) -> None:
        self.query_one(QTables).show(self.q, self.current, self.phase)

    def _draw_keyboard(self) -> None:
        if self.keyboard:
            self.query_one(KeyboardPanel).show(self.live.human.keys)

    def _draw_robot(self) -> None:
        """--world ros: where the arm is, and the watchdog's stop in plain words until resumed."""
        run = self.live
        cause = run.pending_watchdog()
        if cause != self._watchdog_shown:
            self._watchdog_shown = cause
            if cause is not None:
                self.notify(
                    f"the watchdog stopped the robot: {cause}",
                    title="WATCHDOG STOP",
                    severity="error",
                    timeout=30,
                )
            self._draw_status()
        self.query_one(RobotPanel).show(run.robot_state(), cause)

    def _add_row(self, row: dict[str, Any]) -> None:
        self.rows.append(row)
        self.query_one(EpisodeLog).add_episode(row)

    def _draw_perf(self) -> None:
        self.query_one(PerfSummary).show(self.rows, self.live.pid)

    def _draw_plot(self) -> None:
        self.query_one(PreferencePlot).show(self.rows)


def make_console(run: LiveRun, **kw: Any) -> ConsoleApp:
    """The console for a run, as `colearn run` and the tests build it."""
    return ConsoleApp(run, **kw)
