"""`--human keyboard`: the simulated human's hand driven by a person at the keyboard.

The world still simulates the hand's motion (entering the workspace takes a moment, the palm
turns, a grasp closes); the person only decides, by key, what the hand should do. The button
stage of the secondary task runs by itself (hold_seconds), so the whole study can be tried
without a robot or the asteroid game. The world asks for the intent every `tick_s` of world
time, so a key acts within one tick.

A key is an intent, not a motion: pressed before the robot arrives, g closes the hand the
moment the object is in reach, which is how a person who has never seen the tool acts in time.
Keys pressed during the button stage are kept for the episode (the hand starts out of the
workspace at every reset). `--speed 0.5` halves every motion for a first try. What each key
means physically: docs/live-study.md, section `--human keyboard`.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Final

import numpy as np

from colearn_cli.core.humans import HumanModel, Intent, Perception

#: key -> what it toggles, as the console's hand line (tui/panels/keyboard.py) names it
KEYS: Final = (
    ("h", "hand", "hand in / out of the workspace"),
    ("u", "palm_up", "palm up / down"),
    ("g", "grasp", "grasp / let go"),
    ("p", "pull", "pull / stop pulling"),
    ("t", "tracking", "track / lose the asteroid"),
)


@dataclass
class KeyState:
    hand: bool = False
    palm_up: bool = True
    grasp: bool = False
    pull: bool = False
    tracking: bool = True


class KeyboardHuman(HumanModel):
    """A HumanModel whose intent is whatever the keys say now."""

    name = "keyboard"
    description = "a person at the keyboard moves the simulated hand"

    def __init__(self, tick_s: float = 0.05) -> None:
        self.tick_s = tick_s
        self.keys = KeyState()
        self.episodes = 0

    def toggle(self, what: str) -> bool:
        """Flip one of KeyState's fields; returns the new value. Pulling implies grasping."""
        k = self.keys
        value = not getattr(k, what)
        setattr(k, what, value)
        if what == "pull" and value:
            k.grasp = True
            k.hand = True
        if what == "grasp" and not value:
            k.pull = False
        if what in ("grasp",) and value:
            k.hand = True
        if what == "hand" and not value:
            k.grasp = k.pull = False
        return value

    def begin_episode(self, rng: np.random.Generator) -> None:
        # every episode starts with the hand out of the workspace (docs/method.md section 1)
        palm = self.keys.palm_up
        self.keys = KeyState(palm_up=palm)

    def act(self, perception: Perception, t: float) -> Intent:
        k = self.keys
        if perception.task_stage != "running":
            return Intent(
                hand_in_ws=False, palm_up=k.palm_up, hold_button=True, reconsider_after=self.tick_s
            )
        return Intent(
            hand_in_ws=k.hand,
            palm_up=k.palm_up,
            grasp=k.grasp,
            pull=k.pull,
            tracking=k.tracking,
            hold_button=False,
            reconsider_after=self.tick_s,
        )

    def end_episode(self, score: float) -> None:
        self.episodes += 1

    def reaction_time(self, rng: np.random.Generator) -> float:
        return self.tick_s

    @property
    def strategy(self) -> str | None:
        return None

    def state_dict(self) -> dict:
        return {"episodes": self.episodes}

    def load_state_dict(self, state: dict) -> None:
        self.episodes = int(state.get("episodes", 0))
