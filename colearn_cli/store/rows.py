"""The rows of a finished episode as the store writes them: the episode, its steps, its
Q-table (as JSON text), in the columns of db/migrations."""

from __future__ import annotations

import json
import math
from collections.abc import Sequence
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any

from colearn_cli.core.records import fast_init

if TYPE_CHECKING:
    from colearn_cli.core.outcome import EpisodeResult


@fast_init
@dataclass(frozen=True, slots=True)
class EpisodeRow:
    """One finished episode as the store writes it."""

    participant_id: str
    episode: int
    set_index: int
    session_id: int | None
    #: an EpisodeResult (core/outcome.py), typed Any: the optional compiled build compiles this
    #: module, and a compiled field of a class from a module not yet imported (the store is
    #: imported before any episode ran, and `colearn participant list` never imports one)
    #: would be checked against a class that does not exist yet
    result: Any
    q_after: Sequence[float]
    set_clock_start_s: float
    wall_start: float
    wall_end: float
    mono_start: float
    mono_end: float


_EPISODE_COLS = (
    "participant_id",
    "episode",
    "set_index",
    "session_id",
    "outcome",
    "end_cause",
    "score",
    "robot_reward",
    "seconds_left",
    "duration_s",
    "strategy",
    "liability",
    "epsilon_before",
    "epsilon_after",
    "n_steps",
    "explored_steps",
    "human_strategy",
    "p_palm_up",
    "p_palm_down",
    "set_clock_start_s",
    "t_reset",
    "t_start",
    "t_end",
    "wall_start",
    "wall_end",
    "mono_start",
    "mono_end",
)
_STEP_COLS = (
    "participant_id",
    "episode",
    "step",
    "phase",
    "state",
    "action",
    "reward",
    "next_phase",
    "next_state",
    "done",
    "explored",
    "epsilon",
    "delta",
    "t_start",
    "t_end",
    "hand_in_ws",
    "palm_up",
    "displaced",
    "partly_open",
    "initial",
)
_INSERT_EPISODE = f"INSERT INTO episodes ({', '.join(_EPISODE_COLS)}) VALUES ({', '.join('?' * len(_EPISODE_COLS))})"
_INSERT_STEP = (
    f"INSERT INTO steps ({', '.join(_STEP_COLS)}) VALUES ({', '.join('?' * len(_STEP_COLS))})"
)
_INSERT_Q = "INSERT INTO qtables (participant_id, episode, q_json) VALUES (?, ?, ?)"


#: round(x, 12) and its JSON text per Q-value seen: an episode changes a handful of a table's
#: entries, so the rest are the texts of the episode before. Only those are worth keeping: the
#: dictionary is cleared at _Q_TEXT_MAX entries (some 800 episodes of one participant, then 27
#: misses). At 100,000 it held some 17 MB, a third of a sweep writer's peak memory
_Q_TEXT: dict[float, str] = {}
_Q_TEXT_MAX = 4096


def q_json(q: Sequence[float]) -> str:
    """json.dumps([round(float(x), 12) for x in q]), byte for byte, in a fraction of the time."""
    texts = _Q_TEXT
    out = []
    for x in q:
        if x == 0.0:  # not a key: -0.0 == 0.0, and json writes them apart
            out.append("-0.0" if math.copysign(1.0, x) < 0 else "0.0")
            continue
        t = texts.get(x)
        if t is None:
            x = float(x)
            if x != x or x in (math.inf, -math.inf):  # json's NaN and Infinity
                return json.dumps([round(float(v), 12) for v in q])
            if len(texts) >= _Q_TEXT_MAX:
                texts.clear()
            t = texts[x] = repr(round(x, 12))
        out.append(t)
    return "[" + ", ".join(out) + "]"


def _episode_values(row: EpisodeRow) -> tuple[Any, ...]:
    r: EpisodeResult = row.result
    return (
        row.participant_id,
        row.episode,
        row.set_index,
        row.session_id,
        r.outcome,
        r.end_cause,
        r.score,
        r.robot_reward,
        r.seconds_left,
        r.duration_s,
        r.strategy,
        r.liability,
        r.epsilon_before,
        r.epsilon_after,
        len(r.steps),
        sum(1 for s in r.steps if s.explored),
        r.human_strategy,
        r.preference.get("palm_up"),
        r.preference.get("palm_down"),
        row.set_clock_start_s,
        r.t_reset,
        r.t_start,
        r.t_end,
        row.wall_start,
        row.wall_end,
        row.mono_start,
        row.mono_end,
    )


def _step_values(row: EpisodeRow) -> list[tuple[Any, ...]]:
    pid, ep = row.participant_id, row.episode
    out = []
    for s in row.result.steps:
        o = s.observation
        out.append(
            (
                pid,
                ep,
                s.index,
                s.phase,
                s.state,
                s.action,
                s.reward,
                s.next_phase,
                s.next_state,
                int(s.done),
                int(s.explored),
                s.epsilon,
                s.delta,
                s.t_start,
                s.t_end,
                int(o.hand_in_ws),
                int(o.palm_up),
                int(o.displaced),
                int(o.partly_open),
                int(o.initial),
            )
        )
    return out
