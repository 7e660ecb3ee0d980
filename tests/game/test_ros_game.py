"""A live participant's game drives the ROS world's secondary task: a real `colearn game`
process in a pty, the GameLink as the RosWorld's task_source (over the test rosbridge and
its kinematic lab), and the episode state machine judging the episode.

The test is the participant: it holds the space bar until the bar fills, then looks away;
the game fails the task, the episode ends as a secondary-task failure (human liable, -10),
and the game shows that score. A game killed mid-episode aborts the episode.
"""

from __future__ import annotations

import sys
import time
from types import SimpleNamespace

import pytest

from colearn_cli.core.episode import run_episode
from colearn_cli.core.protocol import load_protocol
from colearn_cli.core.signals import RUNNING
from colearn_cli.game.link import GAME_DISCONNECTED, GameLink, episode_seed
from tests.game.terminal import Terminal, colearn_exe
from tests.worlds.lab_process import LabProcess
from tests.worlds.scripted import ScriptedRobot, policy

pytestmark = pytest.mark.skipif(sys.platform == "win32", reason="needs a POSIX pseudo-terminal")

TASK = {
    "hold_seconds": 0.5,
    "track_grace_seconds": 0.5,
    "track_radius": 0.1,
    "asteroid_speed": 0.05,
    "episode_seconds": 8.0,
}


def wait_for(predicate, timeout: float = 20.0) -> None:
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        if predicate():
            return
        time.sleep(0.01)
    raise AssertionError("condition not reached")


def hold_space(term: Terminal, seconds: float) -> None:
    """A held key as the terminal sends it: a press, then auto-repeat every 50 ms."""
    end = time.monotonic() + seconds
    while time.monotonic() < end:
        term.write(" ")
        time.sleep(0.05)


@pytest.fixture
def lab_with_game():
    from colearn_cli.worlds.ros import RosWorld

    protocol = load_protocol("thesis").with_overrides(TASK)
    link = GameLink(protocol, port=0, participant="P-ROS")
    # the lab (bridge, driver, tracker) in a process of its own, as in the field: sharing this
    # process's GIL with the world, the game link and the terminal's reader, its glove went
    # quiet for 435 ms once on a quiet machine and the watchdog aborted the episode
    lab = LabProcess()
    world = RosWorld(protocol, lab.hw, task_source=link)
    port = link.start_in_thread()
    term = Terminal([colearn_exe(), "game", "--connect", f"127.0.0.1:{port}", "--sound", "off"])
    try:
        assert link.wait_connected(30.0)
        yield SimpleNamespace(world=world, protocol=protocol), link, term
    finally:
        term.close()
        link.close()
        world.close()
        lab.close()


def test_losing_the_asteroid_fails_the_ros_episode_and_the_game_shows_its_score(lab_with_game):
    lab, link, term = lab_with_game
    link.begin_episode(1, episode_seed("P-ROS", 1), set_number=1)
    wait_for(lambda: any(e["type"] == "episode_start" for e in link.events))

    def participant() -> None:
        hold_space(term, 0.8)  # the bar fills over 0.5 s; letting go starts the clock
        wait_for(lambda: link.status().stage == RUNNING, timeout=5)
        term.mouse_to(0, 1)  # the pointer never finds the asteroid: lost past the grace

    import threading

    person = threading.Thread(target=participant)
    person.start()
    res = run_episode(lab.world, ScriptedRobot(policy(start="wait")), lab.protocol, lab.world.rules)
    person.join(10)
    assert res.outcome == "failure" and res.end_cause == "secondary_task", res.end_cause
    assert res.liability == "human" and res.score == -10
    link.end_episode(1, res.outcome, res.score, res.seconds_left, reason=res.end_cause)
    wait_for(lambda: b"Episode failed" in term.output, timeout=5)
    kinds = [e["type"] for e in link.events_for(1)]
    assert kinds[0] == "episode_start" and kinds[-1] == "episode_result"
    assert "task_failed" in kinds and "button_released" in kinds


def test_a_game_killed_mid_episode_aborts_the_ros_episode(lab_with_game):
    lab, link, term = lab_with_game
    link.begin_episode(1, episode_seed("P-ROS", 1))
    wait_for(lambda: any(e["type"] == "episode_start" for e in link.events))

    def participant() -> None:
        hold_space(term, 0.2)  # the episode has begun: the button is down
        wait_for(lambda: any(e["type"] == "button_held" for e in link.events))
        term.close()  # the participant's terminal goes away

    import threading

    threading.Thread(target=participant).start()
    res = run_episode(lab.world, ScriptedRobot(policy(start="wait")), lab.protocol, lab.world.rules)
    assert res.outcome == "aborted" and GAME_DISCONNECTED in res.end_cause


def test_a_game_gone_before_the_button_is_pressed_is_waited_for(lab_with_game):
    lab, link, term = lab_with_game
    link.begin_episode(1, episode_seed("P-ROS", 1))
    wait_for(lambda: any(e["type"] == "episode_start" for e in link.events))
    term.close()  # gone before the participant began: the episode waits in its button stage
    wait_for(lambda: not link.connected)
    assert link.abort_cause() is None
    again: list[Terminal] = []

    def participant() -> None:
        again.append(
            Terminal(
                [colearn_exe(), "game", "--connect", f"127.0.0.1:{link.port}", "--sound", "off"]
            )
        )
        wait_for(lambda: link.connected, timeout=30)
        wait_for(lambda: [e["type"] for e in link.events].count("episode_start") == 2)  # sent again
        hold_space(again[0], 0.8)
        wait_for(lambda: link.status().stage == RUNNING, timeout=5)

    import threading

    person = threading.Thread(target=participant)
    person.start()
    try:
        res = run_episode(
            lab.world, ScriptedRobot(policy(start="wait")), lab.protocol, lab.world.rules
        )
        person.join(30)
        assert res.outcome == "failure" and res.end_cause == "secondary_task"
    finally:
        for t in again:
            t.close()
