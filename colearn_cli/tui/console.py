"""The experimenter's console: one Textual app that runs a live participant through every set.

The Study runs in a thread worker; the runner's events arrive as Message dataclasses
(tui/messages.py) posted without waiting, so the console never holds the study loop back.
Every key acts through a LiveRun method that returns at once. Between sets the questionnaire
screen for that set is pushed (after the last set, the interview screen too); the study thread
waits for them on `LiveRun.between_done`.

`make_console(run)` is the one factory: `colearn run`, the tests and the benchmark build the
app through it.
"""

from __future__ import annotations

import time
from typing import Any, ClassVar

import numpy as np
from rich import box
from rich.table import Table
from rich.text import Text
from textual import on, work
from textual.app import App, ComposeResult
from textual.binding import Binding, BindingType
from textual.containers import Horizontal, Vertical
from textual.css.query import NoMatches
from textual.screen import ModalScreen, Screen
from textual.widgets import DataTable, Digits, Footer, Input, Static

from colearn_cli.core.metrics import measures
from colearn_cli.live.runner import (
    BETWEEN,
    FINISHED,
    PAUSED,
    PAUSING,
    RUNNING,
    STOPPED,
    STOPPING,
    WAITING,
    WATCHDOG,
    LiveRun,
)
from colearn_cli.tui import messages as m

STATE_TEXT = {
    WAITING: ("press space to start the set", "yellow"),
    RUNNING: ("running", "green"),
    PAUSING: ("pausing after this episode (space: keep going)", "yellow"),
    PAUSED: ("paused (space resumes)", "yellow"),
    STOPPING: ("EMERGENCY STOP: aborting the episode", "bold white on red"),
    STOPPED: ("EMERGENCY STOP: robot stopped, set paused (space resumes)", "bold white on red"),
    WATCHDOG: (
        "WATCHDOG STOP: the robot is held, set paused; check the cause (space resumes)",
        "bold white on red",
    ),
    BETWEEN: ("questionnaire", "cyan"),
    "quitting": ("quitting", "yellow"),
    FINISHED: ("finished: every set is done (q quits)", "bold green"),
}
STAGE_TEXT = {
    None: "-",
    "button": "holding the button",
    "running": "running",
    "done": "score shown",
}
OBS_NAMES = (
    ("hand_in_ws", "hand in workspace"),
    ("palm_up", "palm up"),
    ("displaced", "displaced"),
    ("partly_open", "partly open"),
    ("initial", "initial"),
)


def bar(used: float, length: float, width: int = 30) -> str:
    frac = 0.0 if length <= 0 else max(0.0, min(1.0, used / length))
    full = round(frac * width)
    return "█" * full + "░" * (width - full)


def mmss(seconds: float | None) -> str:
    if seconds is None:
        return "--:--"
    s = max(0, int(seconds + 0.999))  # a clock shows 00:01 until the last second is gone
    return f"{s // 60:02d}:{s % 60:02d}"


def q_table(
    title: str,
    agent_shape: Any,
    index: dict,
    phase: str,
    q: np.ndarray,
    current: tuple[str, str, str] | None,
) -> Table:
    """One phase's Q-table: values coloured by sign, the current (state, action) highlighted."""
    actions = agent_shape.actions[phase]
    t = Table(
        title=title,
        title_justify="left",
        expand=False,
        padding=(0, 0),
        show_edge=False,
        pad_edge=False,
        box=box.SIMPLE_HEAD,
    )  # narrow: the three tables fit 120 columns
    t.add_column("state", style="dim")
    for a in actions:
        t.add_column(a, justify="right")
    for s in agent_shape.states[phase]:
        cells: list[Text | str] = [s]
        for a in actions:
            v = float(q[index[(phase, s, a)]])
            style = "green" if v > 0 else ("red" if v < 0 else "dim")
            if current is not None and current == (phase, s, a):
                style = f"bold reverse {style}"
            elif current is not None and current[:2] == (phase, s):
                style = f"underline {style}"
            cells.append(Text(f"{v:6.2f}", style=style))
        t.add_row(*cells)
    return t


class NoteScreen(ModalScreen[str | None]):
    """A timestamped note: the time is the moment the key was pressed."""

    BINDINGS: ClassVar[list[BindingType]] = [Binding("escape", "cancel", "Cancel")]
    DEFAULT_CSS = """
    NoteScreen { align: center middle; }
    #note-box { width: 70; height: auto; border: round $accent; padding: 1 2; background: $surface; }
    """

    def __init__(self, heading: str) -> None:
        super().__init__()
        self.heading = heading

    def compose(self) -> ComposeResult:
        with Vertical(id="note-box"):
            yield Static(self.heading)
            yield Input(placeholder="what happened (enter saves, escape cancels)", id="note-input")

    @on(Input.Submitted)
    def _submit(self, event: Input.Submitted) -> None:
        self.dismiss(event.value.strip() or None)

    def action_cancel(self) -> None:
        self.dismiss(None)


class OverrideScreen(ModalScreen[str | None]):
    """Change who is liable for the last failure; dismisses with the reason (may be empty)."""

    BINDINGS: ClassVar[list[BindingType]] = [Binding("escape", "cancel", "Cancel")]
    DEFAULT_CSS = """
    OverrideScreen { align: center middle; }
    #override-box { width: 74; height: auto; border: round $warning; padding: 1 2; background: $surface; }
    """

    def __init__(self, heading: str) -> None:
        super().__init__()
        self.heading = heading

    def compose(self) -> ComposeResult:
        with Vertical(id="override-box"):
            yield Static(self.heading)
            yield Input(
                placeholder="reason (optional); enter confirms, escape cancels", id="override-input"
            )

    @on(Input.Submitted)
    def _submit(self, event: Input.Submitted) -> None:
        self.dismiss(event.value.strip())

    def action_cancel(self) -> None:
        self.dismiss(None)


class ConfirmQuit(ModalScreen[bool]):
    BINDINGS: ClassVar[list[BindingType]] = [
        Binding("y,q", "answer(True)", "Yes, quit"),
        Binding("n,escape", "answer(False)", "No"),
    ]
    DEFAULT_CSS = """
    ConfirmQuit { align: center middle; }
    #quit-box { width: 64; height: auto; border: round $error; padding: 1 2; background: $surface; }
    """

    def compose(self) -> ComposeResult:
        with Vertical(id="quit-box"):
            yield Static(
                "Quit colearn run?\n\nEverything stored stays; continue later with --resume.\n\n"
                "y: quit    n: stay"
            )

    def action_answer(self, yes: bool) -> None:
        self.dismiss(yes)


class PlaceholderScreen(Screen[None]):
    """Stands in for a screen whose module is missing; records nothing."""

    BINDINGS: ClassVar[list[BindingType]] = [Binding("enter,escape", "done", "Continue")]

    def __init__(self, text: str) -> None:
        super().__init__()
        self.text = text

    def compose(self) -> ComposeResult:
        yield Static(self.text, id="placeholder")
        yield Footer()

    def action_done(self) -> None:
        self.dismiss(None)


class ConsoleApp(App[None]):
    """The experimenter's console for one LiveRun."""

    TITLE = "colearn run"
    CSS = """
    #top { height: 5; }
    #setclock-box { width: 34; padding: 0 1; border: round $accent; }
    #setclock-label { height: 1; }
    #setclock { width: auto; }
    #episode-box { width: 1fr; border: round $accent; padding: 0 1; }
    #status { height: 1; padding: 0 1; }
    #now { height: 4; padding: 0 1; border: round $panel; }
    #qtables { height: auto; max-height: 12; padding: 0 1; border: round $panel; overflow-x: auto; }
    .qtable { width: auto; margin: 0 3 0 0; }
    #bottom { height: 1fr; }
    #log { width: 3fr; border: round $panel; }
    #side { width: 2fr; }
    #perf { height: auto; border: round $panel; padding: 0 1; }
    #pref { height: 1fr; min-height: 8; border: round $panel; }
    #keyboard { height: auto; padding: 0 1; color: $warning; }
    #robot { height: auto; padding: 0 1; }
    """

    BINDINGS: ClassVar[list[BindingType]] = [
        Binding("space", "toggle", "Start/pause"),
        Binding("a", "abort", "Abort episode"),
        Binding("o", "override", "Override liability"),
        Binding("n", "note", "Note"),
        Binding("e", "estop", "EMERGENCY STOP"),
        # from every screen, even while a note is being typed
        Binding("ctrl+e", "estop", "Emergency stop", show=False, priority=True),
        Binding("f", "figures", "Figures"),
        Binding("q", "quit_run", "Quit"),
        Binding("ctrl+q", "quit_run", "Quit", show=False, priority=True),
        Binding("h", "key_human('hand')", "Hand in/out"),
        Binding("u", "key_human('palm_up')", "Palm"),
        Binding("g", "key_human('grasp')", "Grasp"),
        Binding("p", "key_human('pull')", "Pull"),
        Binding("t", "key_human('tracking')", "Track"),
        # --world ros: the experimenter's judgement of the object (the real robot cannot feel it)
        Binding("s", "mark('success')", "Mark handed over"),
        Binding("x", "mark('drop')", "Mark dropped"),
    ]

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
        self._phase_index: dict[str, list[int]] = {}
        self._q_drawn: dict[str, tuple] = {}
        #: (what, seconds from the study thread's event to the first screen refresh showing it)
        self.latencies: list[tuple[str, float]] = []

    # -- layout -----------------------------------------------------------------------------
    def compose(self) -> ComposeResult:
        from textual_plotext import PlotextPlot

        yield Static("", id="status")
        with Horizontal(id="top"):
            with Vertical(id="setclock-box"):
                yield Static("", id="setclock-label")
                yield Digits("--:--", id="setclock")
            yield Static("", id="episode-box")
        yield Static("", id="now")
        with Horizontal(id="qtables"):
            shape = self.live.agent.shape
            for phase in shape.phases:
                yield Static("", id=f"q-{phase}", classes="qtable")
        if self.keyboard:
            yield Static("", id="keyboard")
        if self.real_robot:
            yield Static("", id="robot")
        with Horizontal(id="bottom"):
            yield DataTable(id="log", zebra_stripes=True, cursor_type="row")
            with Vertical(id="side"):
                yield Static("", id="perf")
                yield PlotextPlot(id="pref")
        yield Footer()

    def on_mount(self) -> None:
        log = self.query_one("#log", DataTable)
        log.add_columns(
            "#", "set", "outcome", "score", "strategy", "liability", "override", "steps", "ε"
        )
        log.can_focus = False
        plot = self.query_one("#pref")
        plot.plt.title("P = Q(drop) - Q(serve)")
        self.live.listener = self._listen
        self.live.after_set = self._after_set
        for r in self.live.ops.episodes_with_overrides(
            self.live.pid
        ):  # a resumed run shows its history
            self._add_row({**r, "steps": r["n_steps"]})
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
            self._boundary(msg.set_index, msg.last)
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

    # -- drawing ----------------------------------------------------------------------------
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
        st = run.robot_state() or {}
        parts: list[Any] = [
            "robot: ",
            (str(st.get("location") or "-"), "bold"),
            f" · turned {st.get('orientation') or '-'} · action {st.get('action') or '-'}"
            "   (s: mark handed over, x: mark dropped)",
        ]
        if cause is not None:
            parts += [
                "\n",
                ("WATCHDOG STOPPED THE ROBOT: ", "bold white on red"),
                (cause, "bold red"),
                "  (it stays still; space resumes once the cause is fixed)",
            ]
        self.query_one("#robot", Static).update(Text.assemble(*parts))

    def _quietly(self, draw: Any) -> None:
        try:
            draw()
        except NoMatches:  # the console is closing: its widgets are gone
            pass

    def _draw_status(self) -> None:
        run = self.live
        state = "finished" if self.finished else run.state
        text, style = STATE_TEXT.get(state, (state, ""))
        if state == WATCHDOG and run.watchdog_cause:
            text = f"WATCHDOG STOP: {run.watchdog_cause} · robot held, set paused (space resumes)"
        if self.ended and not self.finished and not self.error:
            text, style = "stopped: continue later with --resume", "yellow"
        line = Text.assemble(
            (f" {run.pid} ", "bold"),
            f" protocol {run.protocol.name} · world {run.opts.world} · "
            f"human {getattr(run.human, 'name', None) or 'person'} · ",
            (text, style),
        )
        self.query_one("#status", Static).update(line)

    def _draw_clock(self) -> None:
        left = self.live.set_left()
        self.query_one("#setclock-label", Static).update(
            f"Set {self.set_index} of {self.live.protocol.sets} · left"
        )
        text = mmss(left)
        self.query_one("#setclock", Digits).update(text)
        if text == "00:00" and self.zero_shown_at is None and self.live.state != WAITING:
            self.call_after_refresh(self._zero_shown)

    def _zero_shown(self) -> None:
        if self.zero_shown_at is None:
            self.zero_shown_at = time.monotonic()

    def _draw_episode(self) -> None:
        used, length = self.live.episode_clock()
        stage = STAGE_TEXT.get(self.stage, self.stage)
        if self.stage == "done" and self.last_score is not None:
            stage = f"score shown: {self.last_score:+.1f}"
        elif self.stage == "done":
            stage = "aborted"
        head = f"Episode {self.episode if self.episode is not None else '-'}"
        text = Text.assemble(
            (head, "bold"),
            f" · phase {self.phase or '-'} · secondary task: {stage}\n",
            (bar(used, length), "cyan"),
            f" {max(0.0, length - used):4.1f} s left of {length:.0f} s",
        )
        self.query_one("#episode-box", Static).update(text)

    def _draw_now(self) -> None:
        parts: list[Any] = ["observation: "]
        for key, label in OBS_NAMES:
            on_ = self.observation.get(key)
            parts.append(("● " if on_ else "○ ", "green" if on_ else "dim"))
            parts.append((f"{label}  ", "" if on_ else "dim"))
        how = "-" if self.explored is None else ("explored" if self.explored else "greedy")
        parts.append("\nlast action: ")
        parts.append((self.last_action or "-", "bold"))
        parts.append(f" ({how}) · ε {self.epsilon:.3f}")
        self.query_one("#now", Static).update(Text.assemble(*parts))

    def _draw_q(self) -> None:
        """Redraw only the phases whose values or highlight changed (rendering a table is the
        console's most expensive step)."""
        agent = self.live.agent
        for phase in agent.shape.phases:
            idx = self._phase_index.setdefault(
                phase, [i for i, e in enumerate(agent.entries) if e[0] == phase]
            )
            mark = self.current if self.current is not None and self.current[0] == phase else None
            key = (tuple(float(self.q[i]) for i in idx), mark, phase == self.phase)
            if self._q_drawn.get(phase) == key:
                continue
            self._q_drawn[phase] = key
            title = f"{phase}{' ◀' if phase == self.phase else ''}"
            self.query_one(f"#q-{phase}", Static).update(
                q_table(title, agent.shape, agent.index, phase, self.q, mark)
            )

    def _draw_keyboard(self) -> None:
        if not self.keyboard:
            return
        k = self.live.human.keys
        state = (
            f"your hand: {'IN' if k.hand else 'out'} · palm {'up' if k.palm_up else 'down'} · "
            f"{'grasping' if k.grasp else 'not grasping'} · {'PULLING' if k.pull else 'not pulling'} · "
            f"asteroid {'tracked' if k.tracking else 'LOST'}   (h u g p t)"
        )
        self.query_one("#keyboard", Static).update(state)

    def _add_row(self, row: dict[str, Any]) -> None:
        self.rows.append(row)
        log = self.query_one("#log", DataTable)
        outcome_style = {"success": "green", "failure": "red", "aborted": "yellow"}.get(
            row["outcome"], ""
        )
        log.add_row(
            str(row["episode"]),
            str(row["set_index"]),
            Text(row["outcome"], style=outcome_style),
            "-" if row["score"] is None else f"{row['score']:.1f}",
            row["strategy"] or "-",
            row["liability"] or "-",
            row.get("liability_override") or "",
            str(row["steps"]),
            f"{row['epsilon_after']:.3f}",
            key=str(row["episode"]),
        )
        log.scroll_end(animate=False)

    def _draw_perf(self) -> None:
        lines = []
        sets = sorted({r["set_index"] for r in self.rows})
        for s in sets:
            ms = measures([r for r in self.rows if r["set_index"] == s], self.live.pid, s)
            rate = "-" if ms.performance_rate is None else f"{ms.performance_rate:.0f} %"
            lr, lh = ms.liability_shares.get("robot"), ms.liability_shares.get("human")
            split = "-" if lr is None else f"robot {lr * 100:.0f} % / human {lh * 100:.0f} %"
            lines.append(
                f"set {s}: {ms.episodes} ep, performance {rate}, liability {split}"
                + (f", {ms.aborted} aborted" if ms.aborted else "")
            )
        self.query_one("#perf", Static).update("\n".join(lines) or "no episodes yet")

    def _draw_plot(self) -> None:
        plot = self.query_one("#pref")
        plt = plot.plt
        plt.clear_data()
        xs = [r["episode"] for r in self.rows if r.get("p_palm_up") is not None]
        if xs:
            plt.plot(
                xs,
                [r["p_palm_up"] for r in self.rows if r.get("p_palm_up") is not None],
                label="palm up",
            )
            plt.plot(
                xs,
                [r["p_palm_down"] for r in self.rows if r.get("p_palm_up") is not None],
                label="palm down",
            )
        plot.refresh()

    # -- set boundaries ---------------------------------------------------------------------
    def _boundary(self, set_index: int, last: bool) -> None:
        run = self.live

        def done(_: Any = None) -> None:
            run.between_done.set()

        def interview(_: Any = None) -> None:
            if last and run.interview_due():
                self._push_interview(done)
            else:
                done()

        if run.questionnaire_due(set_index):
            self._push_questionnaire(set_index, interview)
        else:
            interview()

    def _push_questionnaire(self, set_index: int, then: Any) -> None:
        run = self.live
        try:
            from colearn_cli.core.questionnaire import load_questionnaire
            from colearn_cli.tui.questionnaire import QuestionnaireScreen
        except ImportError:
            self.push_screen(
                PlaceholderScreen(
                    f"Questionnaire for set {set_index} (placeholder: nothing is recorded). Enter continues."
                ),
                then,
            )
            return
        q = load_questionnaire(run.protocol.questionnaire)

        def after(answers: Any) -> None:
            if answers is None:
                self.notify(
                    f"questionnaire for set {set_index} not stored; later: colearn questionnaire "
                    f"--participant {run.pid} --set {set_index}",
                    severity="warning",
                    timeout=10,
                )
            then()

        self.push_screen(
            QuestionnaireScreen(
                q,
                participant=run.pid,
                set_no=set_index,
                save=lambda a: run.save_questionnaire(set_index, a),
            ),
            after,
        )

    def _push_interview(self, then: Any) -> None:
        run = self.live
        try:
            from colearn_cli.core.interview import load_interview
            from colearn_cli.store import questionnaire as qs
            from colearn_cli.tui.interview import InterviewScreen
        except ImportError:
            self.push_screen(
                PlaceholderScreen("Interview (placeholder: nothing is recorded). Enter continues."),
                then,
            )
            return
        interview = load_interview()
        self.push_screen(
            InterviewScreen(
                interview,
                participant=run.pid,
                notes=qs.interview_notes(run.ops, run.pid),
                save=lambda note: qs.save_interview_note(run.ops, run.pid, interview, note),
            ),
            then,
        )

    # -- keys -------------------------------------------------------------------------------
    def check_action(self, action: str, parameters: tuple[object, ...]) -> bool | None:
        if action == "key_human":
            return self.keyboard and self.screen is self.screen_stack[0]
        if action == "mark":
            return self.real_robot and self.screen is self.screen_stack[0]
        if action in ("toggle", "abort", "override", "note", "estop", "quit_run", "figures"):
            if action in ("quit_run", "estop"):
                return True  # the emergency stop works on every screen
            return len(self.screen_stack) == 1  # only on the console itself
        return True

    def action_toggle(self) -> None:
        self.live.refusal = None
        if not self.live.toggle():
            self.notify(
                self.live.refusal or f"nothing to start or pause now ({self.live.state})",
                severity="warning",
            )
        self._draw_status()

    def action_abort(self) -> None:
        if self.live.abort_episode():
            self.notify(f"episode {self.episode} aborted: kept as aborted, not learned from")
        else:
            self.notify("no episode in progress", severity="warning")

    def action_estop(self) -> None:
        self.live.emergency_stop()
        self._draw_status()

    def action_note(self) -> None:
        wall, mono = self.live.clock.wall(), self.live.clock.now()
        stamp = time.strftime("%H:%M:%S", time.localtime(time.time()))
        heading = f"Note at {stamp} (set {self.set_index}, episode {self.episode or '-'})"

        def save(text: str | None) -> None:
            if text:
                self.live.add_note(text, wall=wall, mono=mono)
                self.notify(f"note stored ({stamp})")

        self.push_screen(NoteScreen(heading), save)

    def action_override(self) -> None:
        last = self.live.last_failure()
        if last is None:
            self.notify("no failure to override yet", severity="warning")
            return
        effective = last["override"] or last["liability"]
        other = "human" if effective == "robot" else "robot"
        heading = (
            f"Episode {last['episode']} failed; liability {effective}"
            f"{' (override)' if last['override'] else ' (automatic)'}.\n"
            f"Enter changes it to {other.upper()}."
        )

        def save(reason: str | None) -> None:
            if reason is None:
                return
            self.live.override_liability(last["episode"], other, reason or None)
            for r in self.rows:
                if r["episode"] == last["episode"]:
                    r["liability_override"] = other
            log = self.query_one("#log", DataTable)
            if str(last["episode"]) in log.rows:
                log.update_cell(str(last["episode"]), log.ordered_columns[6].key, other)
            self._draw_perf()
            self.notify(
                f"episode {last['episode']}: liability {other} (automatic {last['liability']})"
            )

        self.push_screen(OverrideScreen(heading), save)

    def action_quit_run(self) -> None:
        if self.ended:
            self.exit()
            return
        if len(self.screen_stack) > 1 and not isinstance(self.screen, ConfirmQuit):
            self.notify("finish or cancel this screen first", severity="warning")
            return
        if not self.live.can_quit():
            self.notify(
                "quit is possible between episodes: space pauses after this episode, e stops now",
                severity="warning",
                timeout=6,
            )
            return

        def answer(yes: bool | None) -> None:
            if yes and self.live.quit():
                self._quitting = True
                self._draw_status()

        self.push_screen(ConfirmQuit(), answer)

    def action_figures(self) -> None:
        """The report's figures of this participant so far (tui/plots.py); escape returns."""
        try:
            from colearn_cli.analysis.report import load_participant
            from colearn_cli.tui.plots import PlotsScreen
        except ImportError:
            self.push_screen(
                PlaceholderScreen("Figures (placeholder: tui/plots.py is missing). Enter returns.")
            )
            return
        live = self.live
        if live.ops.last_episode(live.pid) == 0:
            self.notify("no episodes yet: the figures come after the first one", severity="warning")
            return
        self.push_screen(PlotsScreen(lambda: load_participant(live.ops, live.pid)))

    def action_mark(self, outcome: str) -> None:
        """The experimenter's mark of the object on the real robot (overrides the inference)."""
        words = {"success": "handed over", "drop": "dropped"}
        if self.live.mark_object(outcome):
            self.notify(f"episode {self.episode}: object marked {words.get(outcome, outcome)}")
        else:
            self.notify(
                "marks are for an episode in progress (after the button)", severity="warning"
            )

    def action_key_human(self, what: str) -> None:
        self.live.human.toggle(what)
        self._draw_keyboard()


def make_console(run: LiveRun, **kw: Any) -> ConsoleApp:
    """The console for a run, as `colearn run` and the tests build it."""
    return ConsoleApp(run, **kw)
