"""The experimenter's console: one Textual app that runs a live participant through every set.

The Study runs in a thread worker; the runner's events arrive as Message dataclasses
(tui/messages.py) posted without waiting, so the console never holds the study loop back.
What the console shows now is one plain record (tui/console_state.py); each panel
(tui/panels/) is drawn from it. The keys, and where and when each works, are in
tui/console_keys.py. Between sets the questionnaire screen for that set is pushed (after the
last set, the interview screen too; tui/between_sets.py); the study thread waits for them on
`LiveRun.between_done`.

The layout fits 100x30 and grows to 200x60: below 120 columns the tables keep their natural
width, from 160 they share the width and the log's columns stand further apart; below 40 rows the P plot gives its place to the per-set
measures (f opens every figure, the P plot among them).

`make_console(run)` is the one factory: `colearn run`, the tests and the benchmark build the
app through it.
"""

from __future__ import annotations

import time
from typing import Any

from textual import on
from textual.app import ComposeResult
from textual.containers import Horizontal, Vertical
from textual.css.query import NoMatches
from textual.widgets import Footer

from colearn_cli.live.runner import WAITING, LiveRun
from colearn_cli.tui import console_state as cs
from colearn_cli.tui import messages as m
from colearn_cli.tui.between_sets import show_between_sets
from colearn_cli.tui.console_keys import ConsoleKeys
from colearn_cli.tui.dialogs import ConfirmQuit, NoteScreen, OverrideScreen, PlaceholderScreen
from colearn_cli.tui.panels.episode import EpisodePanel
from colearn_cli.tui.panels.keyboard import KeyboardPanel
from colearn_cli.tui.panels.log import EpisodeLog
from colearn_cli.tui.panels.now import NowPanel
from colearn_cli.tui.panels.perf import PerfSummary
from colearn_cli.tui.panels.preference import PreferencePlot
from colearn_cli.tui.panels.prompt import (
    KEYBOARD,
    PERSON,
    SIMULATED,
    PromptLine,
    Situation,
    prompt_text,
)
from colearn_cli.tui.panels.qtables import QTables
from colearn_cli.tui.panels.robot import RobotPanel
from colearn_cli.tui.panels.set_clock import SetClock
from colearn_cli.tui.panels.status import StatusLine
from colearn_cli.tui.study_link import StudyLink

__all__ = [
    "ConfirmQuit",
    "ConsoleApp",
    "NoteScreen",
    "OverrideScreen",
    "PlaceholderScreen",
    "make_console",
]


def _now(name: str) -> Any:
    """Read the console state's field as the app's attribute (the tests and the bench read it)."""
    return property(lambda self: getattr(self.now, name))


#: every panel's `_draw_...`, in the order of the first frame (the set clock too: a resumed
#: console shows its time left at once, not from the first tick)
PANELS = ("status", "clock", "episode", "now", "q", "perf", "plot", "keyboard", "prompt")


def _quietly(draw: Any) -> None:
    """Draw, unless the console is closing and the panel's widgets are gone."""
    try:
        draw()
    except NoMatches:
        pass


class ConsoleApp(ConsoleKeys):
    """The experimenter's console for one LiveRun."""

    TITLE = "colearn run"
    ENABLE_COMMAND_PALETTE = False  # its "quit" would bypass the one quitting rule
    CSS = """
    #top { height: 6; }
    #episode-side { width: 1fr; height: 6; border: round $accent; padding: 0 1; }
    #bottom { height: 1fr; min-height: 6; }
    #side { width: 1fr; min-width: 27; }
    #pref { display: block; }
    Screen.-short #pref { display: none; }
    Screen.-short #perf { height: 1fr; }
    """
    VERTICAL_BREAKPOINTS = [(0, "-short"), (40, "-tall")]  # noqa: RUF012
    HORIZONTAL_BREAKPOINTS = [(0, "-narrow"), (160, "-spread")]  # noqa: RUF012

    rows, q, current, phase = _now("rows"), _now("q"), _now("current"), _now("phase")
    observation, last_action, set_index = (
        _now("observation"),
        _now("last_action"),
        _now("set_index"),
    )
    episode, ended, finished = _now("episode"), _now("ended"), _now("finished")

    def __init__(self, run: LiveRun, *, tick_s: float = 0.05) -> None:
        super().__init__()
        self.live = run
        self.tick_s = tick_s
        self.keyboard = getattr(run.human, "name", None) == "keyboard"
        self.real_robot = run.opts.world == "ros"
        who = KEYBOARD if self.keyboard else (PERSON if run.human is None else SIMULATED)
        p = run.protocol
        self.situation = Situation(who, p.sets, p.hold_seconds, p.reset_seconds)
        first = min(run.start_set, p.sets)  # a run resumed after its last set: that set
        self.now = cs.ConsoleState(q=run.agent.q.copy(), epsilon=run.agent.epsilon, set_index=first)
        self._watchdog_shown: str | None = None
        #: the episode the last run left cut off (stored as aborted): the prompt line says so,
        #: where a notification would cover the log and the footer
        self._recovered: int | None = run.recovered
        self._keys_for: tuple[Any, ...] = ()
        self.zero_shown_at: float | None = None  # when the set clock first showed 00:00 (bench)
        #: (what, seconds from the study thread's event to the first screen refresh showing it)
        self.latencies: list[tuple[str, float]] = []

    # -- layout -----------------------------------------------------------------------------
    def compose(self) -> ComposeResult:
        yield StatusLine("", id="status")
        with Horizontal(id="top"):
            yield SetClock(id="setclock-box")
            with Vertical(id="episode-side"):
                yield EpisodePanel("", id="episode-box")
                yield NowPanel("", id="now")
        yield PromptLine("", id="prompt")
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
        self.link = StudyLink(self, self.live, self.latencies)
        for r in self.live.ops.episodes_with_overrides(self.live.pid):
            self._add_row({**r, "steps": r["n_steps"]})  # a resumed run shows its history
        self._draw_all()
        self.set_interval(self.tick_s, self._tick)
        self.run_worker(self.link.run_study, thread=True, exclusive=True, name="study")

    def on_resize(self) -> None:
        _quietly(self._fit)

    def _fit(self) -> None:
        self.query_one(QTables).set_spread(self.size.width >= 160)
        self.query_one(EpisodeLog).fit(self.size.width)
        self._draw_q()
        short = self.size.height < 40  # no room for the P plot: say where it is
        self.query_one(PerfSummary).border_subtitle = "f: figures, P plot" if short else ""

    def on_unmount(self) -> None:
        # however the app ends, the study thread must not be left waiting for it
        self.live.shutdown()

    # -- messages ---------------------------------------------------------------------------
    @on(m.StudyMessage)
    def _study_message(self, msg: m.StudyMessage) -> None:
        try:
            self._handle(msg)
        except NoMatches:  # the console is closing: its widgets are gone
            pass

    def _handle(self, msg: m.StudyMessage) -> None:
        redraw = self.now.apply(msg)
        if isinstance(msg, m.Decided):
            self.link.measure("decision", msg.mono)
        elif isinstance(msg, m.EpisodeEnded):
            self._ended_mono = msg.mono
            self.link.measure("episode_end", msg.mono)
        elif isinstance(msg, m.Committed):
            # the log row appears once the episode is stored: its latency counts from the end
            self.link.measure("log_row", self._ended_mono or msg.mono)
            self.link.measure("log_row_from_commit", msg.mono)
            self._ended_mono = None
            self.query_one(EpisodeLog).add_episode(msg.row)
            # the log row first; the summary and the plot (the slow part) in the next frame
            self.call_after_refresh(_quietly, self._draw_perf)
            self.call_after_refresh(_quietly, self._draw_plot)
        elif isinstance(msg, m.SetBoundary):
            show_between_sets(self, self.live, msg.set_index, msg.last)
        elif isinstance(msg, m.RunEnded):
            if self.now.error:
                self.notify(self.now.error, title="the study stopped", severity="error", timeout=30)
            if self._quitting:
                self.exit()
        for name, draw in (
            (cs.NOW, self._draw_now),
            (cs.Q, self._draw_q),
            (cs.KEYBOARD, self._draw_keyboard),
        ):
            if name in redraw:
                draw()
        self._draw_status()
        self._draw_episode()
        self._draw_prompt()

    _ended_mono: float | None = None

    # -- drawing: each panel from the state above --------------------------------------------
    def _draw_all(self) -> None:
        for name in PANELS:
            getattr(self, f"_draw_{name}")()

    def _tick(self) -> None:
        if not self.screen_stack:  # the app is closing: its screens are gone, the timer not yet
            return
        _quietly(self._draw_clock)
        _quietly(self._draw_episode)
        if self.real_robot:
            _quietly(self._draw_robot)
        run = self.live
        keys_for = (run.state, run.in_episode, self.now.ended, len(self.screen_stack))
        if keys_for != self._keys_for:  # the footer offers what works now
            self._keys_for = keys_for
            self.refresh_bindings()
            _quietly(self._draw_prompt)

    def _draw_status(self) -> None:
        run, now = self.live, self.now
        self.query_one(StatusLine).show(
            pid=run.pid,
            protocol=run.protocol.name,
            world=run.opts.world,
            human=getattr(run.human, "name", None) or "person",
            state=run.state,
            watchdog_cause=run.watchdog_cause,
            ended=now.ended,
            finished=now.finished,
            error=now.error,
        )

    def _draw_prompt(self) -> None:
        run = self.live
        if run.state != WAITING:
            self._recovered = None  # said until the experimenter first starts the set
        text, style = prompt_text(
            self.now,
            run.state,
            situation=self.situation,
            in_episode=run.in_episode,
            watchdog_cause=run.watchdog_cause,
            keys=getattr(run.human, "keys", None),
            recovered=self._recovered,
        )
        self.query_one(PromptLine).show(text, style)

    def _draw_clock(self) -> None:
        text = self.query_one(SetClock).show(
            self.now.set_index, self.live.protocol.sets, self.live.set_left()
        )
        if text == "00:00" and self.zero_shown_at is None and self.live.state != WAITING:
            self.call_after_refresh(self._zero_shown)

    def _zero_shown(self) -> None:
        if self.zero_shown_at is None:
            self.zero_shown_at = time.monotonic()

    def _draw_episode(self) -> None:
        used, length = self.live.episode_clock()
        now = self.now
        self.query_one(EpisodePanel).show(
            episode=now.episode,
            phase=now.phase,
            stage=now.stage,
            score=now.last_score,
            used=used,
            length=length,
        )

    def _draw_now(self) -> None:
        now = self.now
        self.query_one(NowPanel).show(
            observation=now.observation,
            last_action=now.last_action,
            explored=now.explored,
            epsilon=now.epsilon,
            of_episode=now.episode if now.episode_over else None,
        )

    def _draw_q(self) -> None:
        self.query_one(QTables).show(self.now.q, self.now.current, self.now.phase)

    def _draw_keyboard(self) -> None:
        if self.keyboard:
            self.query_one(KeyboardPanel).show(self.live.human.keys)
            self._draw_prompt()  # its hints follow the hand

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
        self.now.rows.append(row)
        self.query_one(EpisodeLog).add_episode(row)

    def _draw_perf(self) -> None:
        self.query_one(PerfSummary).show(self.now.rows, self.live.pid)

    def _draw_plot(self) -> None:
        self.query_one(PreferencePlot).show(self.now.rows)


def make_console(run: LiveRun, **kw: Any) -> ConsoleApp:
    """The console for a run, as `colearn run` and the tests build it."""
    return ConsoleApp(run, **kw)
