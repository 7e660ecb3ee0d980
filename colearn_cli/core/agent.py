"""The robot's learner: phase-decomposed (or flat) Q(lambda) with epsilon-greedy exploration.

docs/method.md section 5, equation numbers as there. A Q-table is one numpy vector over every
(phase, state, action) entry of a TableShape; the traces E have the same layout.
"""

from __future__ import annotations

from array import array
from dataclasses import dataclass
from typing import Any

import numpy as np

from colearn_cli.core import draws
from colearn_cli.core.protocol import Protocol
from colearn_cli.core.records import fast_init, mypyc_attr
from colearn_cli.core.spaces import (
    APPROACH,
    DROP,
    FLAT,
    NEXT_PHASE,
    SERVE,
    START,
    TableShape,
    decomposed_shape,
    flat_shape,
)

TEXT_RULE = "text"
AS_PRINTED_RULE = "as_printed"
#: the TD error's sign (docs/method.md section 5, step 2): target - Q, or Q - target as eq. 4b prints
STANDARD_SIGN = "standard"
AS_PRINTED_SIGN = "as_printed"


@fast_init
@dataclass(frozen=True, slots=True)
class Choice:
    """One decision: the action taken and whether it was an exploratory draw."""

    action: str
    explored: bool
    epsilon: float


@dataclass(frozen=True, slots=True)
class Hyper:
    alpha: float = 0.3
    gamma: float = 0.9
    lam: float = 0.8
    epsilon_start: float = 1.0
    epsilon_decay: float = 0.9
    epsilon_floor: float = 0.2
    epsilon_cap: float = 0.5
    epsilon_rule: str = TEXT_RULE
    td_sign: str = STANDARD_SIGN
    q_init: float = 0.0
    initial_preference: float = 0.0  # P_s at the start: drop minus serve (docs/method.md section 7)

    @classmethod
    def from_protocol(cls, p: Protocol) -> Hyper:
        return cls(
            alpha=p.alpha,
            gamma=p.gamma,
            lam=p.lam,
            epsilon_start=p.epsilon_start,
            epsilon_decay=p.epsilon_decay,
            epsilon_floor=p.epsilon_floor,
            epsilon_cap=p.epsilon_cap,
            epsilon_rule=p.epsilon_rule,
            td_sign=p.td_sign,
            q_init=p.q_init,
            initial_preference=p.initial_preference,
        )


def next_epsilon(epsilon: float, success: bool, h: Hyper) -> float:
    """Equation 6 after an episode: the initial decay, then the chosen rule.

    While epsilon > cap it decays whatever the outcome (seven episodes from 1.0 with 0.9).
    Then the `text` rule exploits more after a success and explores more after a failure;
    `as_printed` swaps the two cases, as the thesis' equation prints them.
    """
    decayed = max(h.epsilon_decay * epsilon, h.epsilon_floor)
    if epsilon > h.epsilon_cap:
        return decayed
    grown = min(epsilon / h.epsilon_decay, h.epsilon_cap)
    exploit_more = success if h.epsilon_rule == TEXT_RULE else not success
    return decayed if exploit_more else grown


# subclassed from source (tests' scripted robot): the compiled build (colearn_cli/compiled.py)
# lets it
@mypyc_attr(allow_interpreted_subclasses=True)
class QLearner:
    """Q(lambda) over a TableShape, with replacing traces that are not cut on exploration."""

    decomposed: bool = True

    def __init__(self, shape: TableShape, hyper: Hyper, rng: np.random.Generator) -> None:
        self.shape = shape
        self.hyper = hyper
        self.rng = rng
        self._draw: Any = draws.stream(rng)  # its single random() (core/draws.py: stream)
        self.entries = shape.entries()
        self.index: dict[tuple[str, str, str], int] = {e: i for i, e in enumerate(self.entries)}
        # per (phase, state): the indices of its actions, in the phase's action order
        self.row: dict[tuple[str, str], np.ndarray] = {}
        self.row_list: dict[tuple[str, str], list[int]] = {}
        for p in shape.phases:
            for s in shape.states[p]:
                idx = [self.index[(p, s, a)] for a in shape.actions[p]]
                self.row[(p, s)] = np.array(idx, dtype=np.intp)
                self.row_list[(p, s)] = idx
        # Q and E live in plain double buffers that `q` and `e` view as numpy arrays (the same
        # memory): the learner reads and writes single entries as Python floats, which is
        # several times faster than numpy scalars for a table of 27 entries, and everyone else
        # sees (and may write) numpy arrays. The arithmetic is the same IEEE double arithmetic.
        n = len(self.entries)
        self._qb = array("d", [0.0]) * n
        self._eb = array("d", [0.0]) * n
        self._q = np.frombuffer(self._qb, dtype=np.float64)
        self._e = np.frombuffer(self._eb, dtype=np.float64)
        # the entries whose trace may be non-zero (set this episode); every other trace is 0
        self._traced: list[int] = []
        self.restart(hyper)

    def restart(self, hyper: Hyper) -> None:
        """Start over without experience under `hyper` (a study's fresh block): the initial
        Q-values, no traces, the first epsilon; the random stream runs on."""
        self.hyper = hyper
        self._q[:] = float(hyper.q_init)
        self._e[:] = 0.0
        if hyper.initial_preference:
            # the orientation choice (approach phase; every flat row): P_s starts at the value
            half = hyper.initial_preference / 2
            for i, (p, _, a) in enumerate(self.entries):
                if p in (APPROACH, FLAT) and a in (DROP, SERVE):
                    self._q[i] += half if a == DROP else -half
        self._traced = []
        self.epsilon = hyper.epsilon_start
        self.episodes_learned = 0

    @property
    def q(self) -> np.ndarray:
        """The Q-table as one vector in `entries` order (a view: writes reach the learner)."""
        return self._q

    @q.setter
    def q(self, values: Any) -> None:
        self._q[:] = values

    @property
    def e(self) -> np.ndarray:
        """The eligibility traces, laid out like `q` (a view)."""
        return self._e

    @e.setter
    def e(self, values: Any) -> None:
        self._e[:] = values
        self._traced = [int(i) for i in np.flatnonzero(self._e)]

    # -- acting -----------------------------------------------------------------------
    def first_phase(self) -> str:
        return START if self.decomposed else FLAT

    def actions(self, phase: str) -> tuple[str, ...]:
        return self.shape.actions[phase]

    def choose(self, phase: str, state: str) -> Choice:
        """Epsilon-greedy; greedy ties are broken at random (the agent's own stream)."""
        actions = self.shape.actions[phase]
        eps = self.epsilon
        rng = self.rng
        if self._draw.random() < eps:
            return Choice(actions[draws.integers(rng, len(actions))], True, eps)
        qb = self._qb
        values = [qb[i] for i in self.row_list[(phase, state)]]
        best = max(values)
        if values.count(best) == 1:
            return Choice(actions[values.index(best)], False, eps)
        ties = [k for k, v in enumerate(values) if v == best]
        return Choice(actions[ties[draws.integers(rng, len(ties))]], False, eps)

    def next_phase(self, phase: str, action: str) -> str | None:
        """The phase an action leads to; None when the robot's part ends (open_full)."""
        if not self.decomposed:
            return None if action == "open_full" else FLAT
        return NEXT_PHASE[(phase, action)]

    # -- learning ---------------------------------------------------------------------
    def begin_episode(self) -> None:
        """Traces are reset to zero at the start of every episode (docs/method.md section 5)."""
        eb = self._eb
        for i in self._traced:  # the only non-zero traces (`e` is written by the learner, or
            eb[i] = 0.0  # through its setter, which finds them)
        self._traced = []

    def max_q(self, phase: str, state: str) -> float:
        qb = self._qb
        best: float = max([qb[i] for i in self.row_list[(phase, state)]])
        return best

    def update(
        self,
        phase: str,
        state: str,
        action: str,
        reward: float,
        next_phase: str | None,
        next_state: str | None,
        done: bool,
    ) -> float:
        """One Q(lambda) step; returns delta.

        target = r if done else r + gamma * max_a' Q(phi', s', a')       (4a, max in the phase reached)
        delta  = target - Q(phi, s, a)                                   (4b, standard sign: decision)
                 Q(phi, s, a) - target with td_sign = "as_printed" (4b as printed: diverges)
        E(phi, s, a) = 1                                                 (replacing trace)
        Q += alpha * delta * E                                           (5)
        E *= gamma * lambda                                              (3)
        """
        h = self.hyper
        qb, eb, traced = self._qb, self._eb, self._traced
        i = self.index[(phase, state, action)]
        target = reward
        if not done:
            assert next_phase is not None and next_state is not None
            target += h.gamma * max([qb[j] for j in self.row_list[(next_phase, next_state)]])
        delta = target - qb[i] if h.td_sign == STANDARD_SIGN else qb[i] - target
        eb[i] = 1.0
        if i not in traced:
            traced.append(i)
        # (5) and (3) over the entries with a trace: every other E is 0, so Q += alpha*delta*0
        # and E *= gamma*lambda leave them as they are, exactly
        step = h.alpha * delta
        decay = h.gamma * h.lam
        for j in traced:
            qb[j] += step * eb[j]
            eb[j] *= decay
        return float(delta)

    def end_episode(self, success: bool) -> float:
        """Epsilon after the episode (equation 6); returns the new epsilon."""
        self.epsilon = next_epsilon(self.epsilon, success, self.hyper)
        self.episodes_learned += 1
        return self.epsilon

    # -- inspection -------------------------------------------------------------------
    def value(self, phase: str, state: str, action: str) -> float:
        return float(self.q[self.index[(phase, state, action)]])

    def table(self, phase: str) -> dict[str, dict[str, float]]:
        """One phase's table as {state: {action: Q}}."""
        return {
            s: {a: self.value(phase, s, a) for a in self.shape.actions[phase]}
            for s in self.shape.states[phase]
        }

    def preference(self, state: str) -> float | None:
        """P_s = Q(approach, s, drop) - Q(approach, s, serve) (docs/method.md section 7)."""
        if self.decomposed:  # value() of both, on the plain buffer: asked after every episode
            qb, index = self._qb, self.index
            return qb[index[(APPROACH, state, DROP)]] - qb[index[(APPROACH, state, SERVE)]]
        return None

    # -- persistence ------------------------------------------------------------------
    def state_dict(self) -> dict[str, Any]:
        """Everything needed to continue bit for bit, as plain JSON-able data."""
        return {
            "kind": "phase" if self.decomposed else "flat",
            "entries": [list(e) for e in self.entries],
            "q": self.q.tolist(),
            "e": self.e.tolist(),
            "epsilon": self.epsilon,
            "episodes_learned": self.episodes_learned,
            "rng": _jsonable(self.rng.bit_generator.state),
        }

    def load_state_dict(self, state: dict[str, Any]) -> None:
        if [tuple(e) for e in state["entries"]] != self.entries:
            raise ValueError("stored agent state has a different table layout than this protocol")
        self.q = np.array(state["q"], dtype=np.float64)
        self.e = np.array(state["e"], dtype=np.float64)  # also finds the live traces
        self.epsilon = float(state["epsilon"])
        self.episodes_learned = int(state["episodes_learned"])
        self.rng.bit_generator.state = state["rng"]


def _jsonable(obj: Any) -> Any:
    if isinstance(obj, dict):
        return {k: _jsonable(v) for k, v in obj.items()}
    if isinstance(obj, (list, tuple)):
        return [_jsonable(v) for v in obj]
    if isinstance(obj, np.integer):
        return int(obj)
    if isinstance(obj, np.ndarray):
        return obj.tolist()
    return obj


@mypyc_attr(allow_interpreted_subclasses=True)
class PhaseQLearner(QLearner):
    """Thesis III-C: one table per phase (27 Q-values with the initial rows, 20 without)."""

    decomposed = True

    def __init__(self, hyper: Hyper, rng: np.random.Generator, initial_rows: bool = True) -> None:
        super().__init__(decomposed_shape(initial_rows), hyper, rng)
        self.initial_rows = initial_rows


@mypyc_attr(allow_interpreted_subclasses=True)
class FlatQLearner(QLearner):
    """The comparison: one table over the four variables and seven actions (112 Q-values)."""

    decomposed = False
    initial_rows = False

    def __init__(self, hyper: Hyper, rng: np.random.Generator) -> None:
        super().__init__(flat_shape(), hyper, rng)


def make_agent(protocol: Protocol, rng: np.random.Generator) -> QLearner:
    hyper = Hyper.from_protocol(protocol)
    if protocol.decomposition:
        return PhaseQLearner(hyper, rng, initial_rows=protocol.initial_rows)
    return FlatQLearner(hyper, rng)
