"""A real `colearn game` process in a pseudo-terminal plays an episode against the runner's link.

The test is the participant: it types the space bar (with auto-repeat) and moves the mouse
(SGR mouse reports, as a terminal sends them) onto the asteroid, whose position it computes
from the same seeded path. Everything crosses a real loopback socket.
"""

from __future__ import annotations

import sys
import time

import pytest

from colearn_cli.core.asteroid import AsteroidPath, TaskSettings
from colearn_cli.core.signals import RUNNING
from colearn_cli.game.link import GameLink
from colearn_cli.tui.game import field_aspect
from tests.game.terminal import COLS, ROWS, Terminal, colearn_exe

FIELD_TOP, FIELD_ROWS = 1, ROWS - 3  # the top line, the field, the hint, the bar

pytestmark = pytest.mark.skipif(sys.platform == "win32", reason="needs a POSIX pseudo-terminal")


def wait_for(predicate, timeout: float = 20.0) -> None:
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        if predicate():
            return
        time.sleep(0.01)
    raise AssertionError("condition not reached")


def test_a_real_game_process_plays_an_episode_over_loopback():
    settings = TaskSettings(
        hold_seconds=0.5, track_grace_seconds=0.6, asteroid_speed=0.05, track_radius=0.15
    )
    link = GameLink(settings, port=0, participant="P-LOOP")
    port = link.start_in_thread()
    term = Terminal([colearn_exe(), "game", "--connect", f"127.0.0.1:{port}", "--sound", "off"])
    try:
        assert link.wait_connected(30.0), term.output[-500:]
        seed = 1234
        link.begin_episode(1, seed=seed, set_number=1)
        wait_for(lambda: any(e["type"] == "episode_start" for e in link.events))
        began = link.events_for(1)[0]["t_monotonic"]
        path = AsteroidPath(seed, settings.asteroid_speed, field_aspect(COLS, FIELD_ROWS))

        def point_at_asteroid() -> None:
            x, y = path.position(time.monotonic() - began)
            term.mouse_to(round(x * (COLS - 1)), FIELD_TOP + round(y * (FIELD_ROWS - 1)))

        # find the asteroid, then hold the space bar (auto-repeat every 50 ms) for 0.8 s
        for _ in range(10):
            point_at_asteroid()
            time.sleep(0.05)
        wait_for(lambda: link.status().tracking)
        for _ in range(16):
            term.write(" ")
            point_at_asteroid()
            time.sleep(0.05)
        # let go: the game sees the release once the repeats stop; the episode clock runs
        wait_for(lambda: link.status().stage == RUNNING, timeout=5.0)
        released = [e for e in link.events_for(1) if e["type"] == "button_released"]
        assert '"complete":true' in released[-1]["payload"]

        # look away: tracking is lost, and past the grace the task fails
        term.mouse_to(0, FIELD_TOP) if path.position(time.monotonic() - began)[
            0
        ] > 0.5 else term.mouse_to(COLS - 1, FIELD_TOP)
        wait_for(lambda: link.status().failed, timeout=5.0)
        link.end_episode(1, "failure", -10.0, seconds_left=18.0, reason="secondary_task")
        wait_for(lambda: b"Episode failed" in term.output, timeout=5.0)

        kinds = [e["type"] for e in link.events_for(1)]
        for expected in (
            "episode_start",
            "tracking_regained",
            "button_held",
            "button_released",
            "tracking_lost",
            "task_failed",
            "episode_result",
        ):
            assert expected in kinds, kinds
        assert "invalid" not in kinds and "out_of_order" not in kinds
        failed = [e for e in link.events_for(1) if e["type"] == "task_failed"][0]
        lost = [e for e in link.events_for(1) if e["type"] == "tracking_lost"][-1]
        assert failed["t_monotonic"] - lost["t_monotonic"] > settings.track_grace_seconds
    finally:
        term.close()
        link.close()
