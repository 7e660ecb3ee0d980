"""What the console shows now: the run's last events folded into one plain record (no Textual).

`ConsoleState.apply(msg)` takes one of tui/messages.py's messages and says which panels must be
redrawn. Between episodes the values of the episode that ended stay visible, marked as that
episode's (`shown_episode`, `episode_over`); when the next episode begins they are cleared.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

import numpy as np

from colearn_cli.tui import messages as m

#: the episode's stages as the console names them (the runner's button stage starts with the reset)
RESET, BUTTON, RUNNING, DONE = "reset", "button", "running", "done"

NOW, Q, KEYBOARD, LOG, PROMPT = "now", "q", "keyboard", "log", "prompt"


@dataclass
class ConsoleState:
    q: np.ndarray
    epsilon: float
    set_index: int
    rows: list[dict[str, Any]] = field(default_factory=list)
    episode: int | None = None
    stage: str | None = None
    phase: str | None = None
    current: tuple[str, str, str] | None = None
    observation: dict[str, bool] = field(default_factory=dict)
    last_action: str | None = None
    explored: bool | None = None
    last_score: float | None = None
    last_outcome: str | None = None
    finished: bool = False
    ended: bool = False
    error: str | None = None

    @property
    def episode_over(self) -> bool:
        """The values shown are those of an episode that has ended (nothing has begun since)."""
        return self.stage == DONE

    def apply(self, msg: m.StudyMessage) -> set[str]:
        """Fold one message in; returns the panels to redraw besides the status and episode."""
        if isinstance(msg, m.SetStarted):
            self.set_index = msg.set_index
            return {PROMPT}
        if isinstance(msg, m.EpisodeBegan):
            self.episode, self.stage = msg.episode, RESET
            self.current, self.phase, self.last_action, self.explored = None, None, None, None
            self.observation, self.last_score, self.last_outcome = {}, None, None
            # every episode starts with the hand out of the workspace
            return {NOW, Q, KEYBOARD, PROMPT}
        if isinstance(msg, m.ButtonStage):
            self.stage = BUTTON
            return {PROMPT}
        if isinstance(msg, m.EpisodeClockStarted):
            self.stage = RUNNING
            return {PROMPT}
        if isinstance(msg, m.Decided):
            self.phase = msg.phase
            self.current = (msg.phase, msg.state_name, msg.action)
            self.last_action, self.explored, self.epsilon = msg.action, msg.explored, msg.epsilon
            self.observation = msg.observation
            if msg.q is not None:
                self.q = msg.q
            return {NOW, Q, PROMPT}
        if isinstance(msg, m.Stepped):
            if msg.q is not None:
                self.q = msg.q  # drawn with the next decision or the stored episode
            return set()
        if isinstance(msg, m.EpisodeEnded):
            self.stage, self.last_score, self.last_outcome = DONE, msg.score, msg.outcome
            return {NOW, PROMPT}
        if isinstance(msg, m.Committed):
            if msg.q is not None:
                self.q = msg.q
            self.epsilon = msg.row["epsilon_after"]
            self.rows.append(msg.row)
            return {Q, LOG, PROMPT}
        if isinstance(msg, m.RunEnded):
            self.ended, self.finished, self.error = True, msg.finished, msg.error
            return {PROMPT}
        return {PROMPT}
