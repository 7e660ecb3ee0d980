"""The prompt line: what is happening now and what the experimenter or the participant may do next.

`prompt_text` is a pure function of the run's state and the console's (tui/console_state.py),
so every case can be tested without a terminal; `PromptLine` draws it, highlighted.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

from rich.text import Text

from colearn_cli.live.runner import (
    BETWEEN,
    PAUSED,
    PAUSING,
    QUITTING,
    STOPPED,
    STOPPING,
    WAITING,
    WATCHDOG,
)
from colearn_cli.tui.console_state import BUTTON, DONE, RESET, RUNNING, ConsoleState
from colearn_cli.tui.panels.base import Panel

KEYBOARD, SIMULATED, PERSON = "keyboard", "simulated", "person"

#: what the robot is doing while a decision's action runs, by (phase, action), then by action
DOING = {
    ("start", "wait"): "waits at home",
    ("transfer", "wait"): "holds the object at the hand",
    ("flat", "wait"): "waits",
    "go_to_human": "is moving towards the hand",
    "drop": "turns the object to drop it and arrives at the hand",
    "serve": "turns the object to serve it and arrives at the hand",
    "open_partial": "opens the gripper partly",
    "open_full": "opens the gripper: it lets go of the object",
    "wait_transfer": "holds the object at the hand",
}


@dataclass(frozen=True)
class Situation:
    """Who plays the human and the protocol's numbers the prompt names."""

    who: str  # keyboard | simulated | person
    sets: int
    hold_seconds: float
    reset_seconds: float


def robot_doing(phase: str | None, action: str | None) -> str | None:
    if action is None:
        return None
    return DOING.get((phase or "", action)) or DOING.get(action) or f"runs {action}"


def _keyboard_hint(phase: str | None, action: str | None, keys: Any) -> str:
    hand_in = bool(keys is not None and keys.hand)
    grasp = bool(keys is not None and keys.grasp)
    if phase in (None, "start", "flat") and action in (None, "wait"):
        if not hand_in:
            return "You: h puts your hand in the workspace; the robot comes when it sees it."
        return "You: hand in; the robot decides whether to come. u turns your palm."
    if action == "go_to_human" or phase == "approach":
        return (
            "You: u palm up or down now (the robot turns the object to match); "
            "g closes your hand as soon as the object is in reach."
        )
    if grasp:
        return "You: your hand closes on the object when it is in reach; p pulls it out."
    return "You: g grasps the object now, p pulls it; otherwise the robot may let it fall."


def prompt_text(
    st: ConsoleState,
    run_state: str,
    *,
    situation: Situation,
    in_episode: bool,
    watchdog_cause: str | None = None,
    keys: Any = None,
    recovered: int | None = None,
) -> tuple[str, str]:
    """(text, style) of the prompt line. `recovered`: the episode a resumed run found cut off
    (stored as aborted), said while the run waits for its first start."""
    who, n = situation.who, st.episode
    if st.ended:
        if st.finished:
            return "Every set is done and stored. q closes the console (it asks first).", "green"
        if st.error:
            return (
                "The study stopped with an error (see the message); the stored episodes are safe. "
                "q closes; --resume continues.",
                "bold red",
            )
        return "The run has stopped; q closes the console; continue later with --resume.", "yellow"
    if run_state == STOPPING:
        return "EMERGENCY STOP: the robot is stopping; the episode is aborted.", "bold red"
    if run_state == STOPPED:
        return (
            "Robot stopped (emergency stop). Nothing moves until space resumes the set; q quits.",
            "bold red",
        )
    if run_state == WATCHDOG:
        return (
            f"The watchdog stopped the robot ({watchdog_cause or 'see above'}). Fix the cause; "
            "nothing moves until space resumes.",
            "bold red",
        )
    if run_state == QUITTING:
        return "Quitting: the episode in progress is stored first.", "yellow"
    if run_state == BETWEEN:
        return (
            f"Set {st.set_index} is over: the participant answers its questionnaire "
            "(escape leaves it for later).",
            "cyan",
        )
    if run_state == WAITING:
        then = " Then follow this line: it says what to press." if who == KEYBOARD else ""
        cut = (
            ""
            if recovered is None
            else f" Resumed: episode {recovered}, cut off when the last run ended, is stored as aborted."
        )
        return (
            f"Set {st.set_index} of {situation.sets} is ready. Experimenter: space starts it.{then}{cut}",
            "bold yellow",
        )
    if run_state == PAUSED:
        return (
            "Paused between episodes. Space resumes the set; n note, f figures, q quit.",
            "yellow",
        )
    after = (
        " The set pauses after this episode (space: keep going)." if run_state == PAUSING else ""
    )
    if not in_episode and st.stage in (None, DONE) and n is None:
        return "The set is running: the first episode begins." + after, "bold"
    if st.stage == RESET:
        hand = {
            KEYBOARD: " Your hand stays out for now.",
            PERSON: " The participant keeps the hand out of the workspace.",
        }.get(who, "")
        return (
            f"Episode {n}: the robot is going home with the object "
            f"(about {situation.reset_seconds:.0f} s).{hand}{after}",
            "bold",
        )
    if st.stage == BUTTON:
        # a simulated world takes the reset inside this stage: home first, then the button
        home = f"the robot goes home (about {situation.reset_seconds:.0f} s), then "
        if who == KEYBOARD:
            text = (
                f"Episode {n}: {home}the button is held for you ({situation.hold_seconds:.0f} s) "
                "and the episode clock runs. Get ready: h hand in, u palm, g grasp."
            )
        elif who == PERSON:
            text = f"Episode {n}: waiting for the participant to hold the button in the game."
        else:
            text = f"Episode {n}: {home}the simulated participant holds the button."
        return text + after, "bold"
    if st.stage == RUNNING:
        doing = robot_doing(st.phase, st.last_action) or "decides what to do"
        text = f"Episode {n}: the robot {doing}."
        if who == KEYBOARD:
            text += " " + _keyboard_hint(st.phase, st.last_action, keys)
        elif who == PERSON:
            text += " Experimenter: s marks handed over, x dropped, if the outcome is unclear."
        return text + after, "bold green"
    if st.stage == DONE:
        outcome = st.last_outcome or "over"
        score = "" if st.last_score is None else f", score {st.last_score:+.1f}"
        nxt = after.strip() or "Next: the robot goes home for the next episode."
        return f"Episode {n} is over ({outcome}{score}). {nxt}", "bold"
    return "The set is running." + after, "bold"


class PromptLine(Panel):
    """One or two highlighted lines under the clocks: now, and what may be done next."""

    DEFAULT_CSS = "PromptLine { height: auto; max-height: 2; padding: 0 1; background: $boost; }"

    def show(self, text: str, style: str) -> None:
        self.update(Text("▶ " + text, style=style))
