"""Each console panel alone, drawn from fixed values (tui/panels/). Regenerate after a deliberate
change with `pytest --snapshot-update tests/tui/test_panels_snapshot.py`."""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

import numpy as np
from textual.app import App, ComposeResult
from textual.widget import Widget

from colearn_cli.core.agent import make_agent
from colearn_cli.core.protocol import load_protocol
from colearn_cli.live.keyboard_human import KeyState
from colearn_cli.live.runner import WATCHDOG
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


class PanelApp(App[None]):
    """One panel on an empty screen; `show(panel)` draws it once mounted."""

    def __init__(self, panel: Widget, show: Callable[[Any], None]) -> None:
        super().__init__()
        self.panel, self._show = panel, show

    def compose(self) -> ComposeResult:
        yield self.panel

    def on_mount(self) -> None:
        self._show(self.panel)


def rows() -> list[dict[str, Any]]:
    """Six stored episodes over two sets, as the runner's `episode_row` makes them."""
    out = []
    for i, (outcome, strategy, liability, pu, pd) in enumerate(
        [
            ("failure", None, "robot", 0.0, 0.0),
            ("success", "S1", None, 0.4, 0.0),
            ("aborted", None, None, None, None),
            ("success", "S2", None, 0.9, -0.3),
            ("failure", None, "human", 1.1, -0.6),
            ("success", "S1", None, 1.6, -0.8),
        ],
        start=1,
    ):
        out.append(
            {
                "episode": i,
                "set_index": 1 if i <= 3 else 2,
                "outcome": outcome,
                "score": None if outcome == "aborted" else (70.0 if outcome == "success" else 10.0),
                "strategy": strategy,
                "liability": liability,
                "liability_override": "human" if i == 1 else None,
                "steps": 3 + i % 3,
                "epsilon_after": 0.3 - 0.01 * i,
                "p_palm_up": pu,
                "p_palm_down": pd,
            }
        )
    return out


def test_status_line_in_a_watchdog_stop(snap_compare) -> None:
    def show(p: StatusLine) -> None:
        p.show(
            pid="P-TE57",
            protocol="thesis",
            world="ros",
            human="person",
            state=WATCHDOG,
            watchdog_cause="tracking lost for 0.6 s",
        )

    assert snap_compare(PanelApp(StatusLine(""), show), terminal_size=(120, 3))


def test_set_clock_shows_whole_digits(snap_compare) -> None:
    assert snap_compare(PanelApp(SetClock(), lambda p: p.show(2, 4, 283.4)), terminal_size=(40, 7))


def test_episode_panel_while_the_episode_runs(snap_compare) -> None:
    def show(p: EpisodePanel) -> None:
        p.show(episode=12, phase="approach", stage="running", score=None, used=7.5, length=20.0)

    assert snap_compare(PanelApp(EpisodePanel(""), show), terminal_size=(80, 5))


def test_now_panel_after_an_explored_decision(snap_compare) -> None:
    def show(p: NowPanel) -> None:
        p.show(
            observation={"hand_in_ws": True, "palm_up": True, "initial": False},
            last_action="serve",
            explored=True,
            epsilon=0.214,
        )

    assert snap_compare(PanelApp(NowPanel(""), show), terminal_size=(100, 5))


def test_q_tables_highlight_the_current_choice(snap_compare) -> None:
    agent = make_agent(load_protocol(), np.random.default_rng(0))
    q = np.linspace(-1.0, 1.5, len(agent.q))

    def show(p: QTables) -> None:
        p.show(q, ("approach", "palm_up", "serve"), "approach")

    assert snap_compare(PanelApp(QTables(agent), show), terminal_size=(120, 12))


def test_keyboard_panel_with_the_hand_in(snap_compare) -> None:
    keys = KeyState(hand=True, palm_up=False, grasp=True)
    assert snap_compare(PanelApp(KeyboardPanel(""), lambda p: p.show(keys)), terminal_size=(120, 3))


def test_robot_panel_held_by_the_watchdog(snap_compare) -> None:
    state = {"location": "at_human", "orientation": "serve", "action": "open_full"}
    assert snap_compare(
        PanelApp(RobotPanel(""), lambda p: p.show(state, "tracking lost for 0.6 s")),
        terminal_size=(120, 4),
    )


def test_episode_log_rows(snap_compare) -> None:
    def show(p: EpisodeLog) -> None:
        for r in rows():
            p.add_episode(r)

    assert snap_compare(PanelApp(EpisodeLog(), show), terminal_size=(90, 10))


def test_perf_summary_per_set(snap_compare) -> None:
    assert snap_compare(
        PanelApp(PerfSummary(""), lambda p: p.show(rows(), "P-TE57")), terminal_size=(80, 5)
    )


def test_preference_plot_over_the_episodes(snap_compare) -> None:
    assert snap_compare(
        PanelApp(PreferencePlot(), lambda p: p.show(rows())), terminal_size=(60, 16)
    )
