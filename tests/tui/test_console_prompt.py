"""The prompt line and the console's record of now: what they say in each moment of an episode,
and that the previous episode's values are cleared or marked between episodes (issue 12)."""

from __future__ import annotations

import numpy as np

from colearn_cli.live.keyboard_human import KeyState
from colearn_cli.live.runner import BETWEEN, PAUSING, RUNNING, WAITING
from colearn_cli.tui import messages as m
from colearn_cli.tui.console_state import ConsoleState
from colearn_cli.tui.panels.episode import bar
from colearn_cli.tui.panels.prompt import KEYBOARD, PERSON, SIMULATED, Situation, prompt_text

THESIS = dict(sets=4, hold_seconds=3.0, reset_seconds=12.0)  # docs/method.md section 1


def state(**kw) -> ConsoleState:  # noqa: ANN003
    return ConsoleState(q=np.zeros(3), epsilon=1.0, set_index=1, **kw)


def say(st: ConsoleState, run_state: str = RUNNING, who: str = KEYBOARD, **kw) -> str:  # noqa: ANN003
    text, _ = prompt_text(st, run_state, situation=Situation(who, **THESIS), in_episode=True, **kw)
    return text


def test_between_episodes_the_last_episode_is_marked_and_the_next_one_starts_clear() -> None:
    st = state()
    st.apply(m.EpisodeBegan(episode=4, set_index=1))
    obs = {"hand_in_ws": True, "palm_up": True}
    st.apply(m.Decided(phase="transfer", state_name="closed", action="open_full", observation=obs))
    st.apply(m.EpisodeEnded(outcome="success", score=31.5))
    assert st.episode_over and st.last_action == "open_full"  # kept, marked as episode 4's
    st.apply(m.EpisodeBegan(episode=5, set_index=1))
    assert not st.episode_over
    assert (st.current, st.last_action, st.observation) == (None, None, {})


def test_the_reset_says_the_robot_is_going_home() -> None:
    st = state()
    st.apply(m.EpisodeBegan(episode=7, set_index=2))
    assert "robot is going home" in say(st) and "12 s" in say(st)
    assert "keeps the hand out" in say(st, who=PERSON)


def test_the_button_stage_tells_a_keyboard_player_to_get_ready() -> None:
    st = state()
    st.apply(m.EpisodeBegan(episode=1, set_index=1))
    st.apply(m.ButtonStage())
    text = say(st)
    assert "button is held for you (3 s)" in text and "h hand in" in text
    assert "holds the button" in say(st, who=SIMULATED)


def test_while_the_robot_moves_the_player_is_told_which_key_acts_now() -> None:
    st = state()
    st.apply(m.EpisodeBegan(episode=1, set_index=1))
    st.apply(m.EpisodeClockStarted())
    assert "h puts your hand in" in say(st, keys=KeyState())
    st.apply(m.Decided(phase="start", state_name="in_ws", action="go_to_human"))
    text = say(st, keys=KeyState(hand=True))
    assert "moving towards the hand" in text and "u palm up or down" in text
    st.apply(m.Decided(phase="transfer", state_name="closed", action="wait"))
    text = say(st, keys=KeyState(hand=True))
    assert "holds the object at the hand" in text and "g grasps" in text
    assert "closes on the object" in say(st, keys=KeyState(hand=True, grasp=True))
    assert "s marks handed over" in say(st, who=PERSON)


def test_the_prompt_says_what_the_experimenter_may_do_between_and_after() -> None:
    st = state()
    assert "space starts it" in say(st, WAITING)
    assert "questionnaire" in say(st, BETWEEN)
    st.apply(m.EpisodeBegan(episode=2, set_index=1))
    st.apply(m.EpisodeEnded(outcome="failure", score=-10.0))
    assert "pauses after this episode" in say(st, PAUSING)
    st.apply(m.RunEnded(finished=True))
    assert "q closes the console (it asks first)" in say(st, RUNNING)


def test_the_episode_bar_counts_down_like_the_thesis_red_bar() -> None:
    assert bar(0.0, 20.0, width=10) == "█" * 10
    assert bar(5.0, 20.0, width=8) == "█" * 6 + "░" * 2
    assert bar(20.0, 20.0, width=10) == "░" * 10
