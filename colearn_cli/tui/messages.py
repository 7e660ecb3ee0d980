"""What the study thread tells the console: the runner's events as small Message dataclasses.

The runner calls `to_message(kind, payload)` in the study thread and posts the result with
`App.post_message`, which is thread safe and never waits; the console handles them in its
own thread. Payloads carry copies (the Q vector), never live objects the study mutates.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

import numpy as np
from textual.message import Message


@dataclass
class StudyMessage(Message):
    mono: float = 0.0  # time.monotonic() when the study thread emitted it
    state: str = ""  # the run's state then


@dataclass
class SetStarted(StudyMessage):
    set_index: int = 0
    left: float = 0.0


@dataclass
class EpisodeBegan(StudyMessage):
    episode: int = 0
    set_index: int = 0


@dataclass
class ButtonStage(StudyMessage):
    pass


@dataclass
class EpisodeClockStarted(StudyMessage):
    length: float = 20.0


@dataclass
class Decided(StudyMessage):
    phase: str = ""
    state_name: str = ""
    action: str = ""
    explored: bool = False
    epsilon: float = 0.0
    observation: dict[str, bool] = field(default_factory=dict)
    q: np.ndarray | None = None


@dataclass
class Stepped(StudyMessage):
    phase: str = ""
    state_name: str = ""
    action: str = ""
    reward: float = 0.0
    done: bool = False
    q: np.ndarray | None = None


@dataclass
class EpisodeEnded(StudyMessage):
    outcome: str = ""
    score: float | None = None


@dataclass
class Committed(StudyMessage):
    row: dict[str, Any] = field(default_factory=dict)
    left: float = 0.0
    q: np.ndarray | None = None


@dataclass
class SetEnded(StudyMessage):
    set_index: int = 0
    episodes: int = 0
    successes: int = 0


@dataclass
class SetBoundary(StudyMessage):
    """After a set: the questionnaire (and after the last set, the interview) is due."""

    set_index: int = 0
    last: bool = False


@dataclass
class StateChanged(StudyMessage):
    pass


@dataclass
class RunEnded(StudyMessage):
    finished: bool = False
    error: str | None = None


def to_message(kind: str, p: dict[str, Any]) -> StudyMessage | None:
    """The Message for one runner event (None for events the console does not show)."""
    base = {"mono": p.get("mono", 0.0), "state": p.get("state", "")}
    if kind == "set_start":
        return SetStarted(**base, set_index=p["set"], left=p["left"])
    if kind == "episode_begin":
        return EpisodeBegan(**base, episode=p["episode"], set_index=p["set"])
    if kind == "button_stage":
        return ButtonStage(**base)
    if kind == "episode_start":
        return EpisodeClockStarted(**base, length=p["deadline"] - p["t0"])
    if kind == "decision":
        c = p["choice"]
        return Decided(
            **base,
            phase=p["phase"],
            state_name=p["state"],
            action=c.action,
            explored=c.explored,
            epsilon=c.epsilon,
            observation=p["observation"].as_dict(),
            q=p.get("q"),
        )
    if kind == "step":
        s = p["step"]
        return Stepped(
            **base,
            phase=s.phase,
            state_name=s.state,
            action=s.action,
            reward=s.reward,
            done=s.done,
            q=p.get("q"),
        )
    if kind == "episode_end":
        r = p["result"]
        return EpisodeEnded(**base, outcome=r.outcome, score=r.score)
    if kind == "committed":
        return Committed(**base, row=p["row"], left=p["left"], q=p.get("q"))
    if kind == "set_end":
        return SetEnded(
            **base, set_index=p["set"], episodes=p["episodes"], successes=p["successes"]
        )
    if kind == "between_sets":
        return SetBoundary(**base, set_index=p["set"], last=p["last"])
    if kind == "state":
        return StateChanged(**base)
    if kind == "run_end":
        return RunEnded(**base, finished=p["finished"], error=p.get("error"))
    return None
