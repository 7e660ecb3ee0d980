"""The robot's phases, observation variables, states, actions and table shapes (docs/method.md section 2-3)."""

from __future__ import annotations

from dataclasses import dataclass
from itertools import product
from typing import Final

# Phase identifiers, in the order the task goes through them (docs/method.md section 3).
START: Final = "start"
APPROACH: Final = "approach"
TRANSFER: Final = "transfer"
PHASES: Final[tuple[str, ...]] = (START, APPROACH, TRANSFER)
#: the single phase of the flat (not decomposed) learner
FLAT: Final = "flat"
#: the terminal pseudo-state (success or failure); it has no Q-values
FINAL: Final = "final"
INITIAL: Final = "initial"

# The four binary observation variables (docs/method.md section 2), in bit order of the flat table.
VARIABLES: Final[tuple[str, ...]] = ("hand_in_ws", "palm_up", "displaced", "partly_open")

# Actions (seven in all: `wait` exists in start and transfer).
WAIT: Final = "wait"
GO_TO_HUMAN: Final = "go_to_human"
DROP: Final = "drop"
SERVE: Final = "serve"
OPEN_PARTIAL: Final = "open_partial"
OPEN_FULL: Final = "open_full"
ACTIONS: Final[tuple[str, ...]] = (WAIT, GO_TO_HUMAN, DROP, SERVE, OPEN_PARTIAL, OPEN_FULL)

PHASE_STATES: Final[dict[str, tuple[str, ...]]] = {
    START: (INITIAL, "out_ws", "in_ws"),
    APPROACH: (INITIAL, "palm_up", "palm_down"),
    TRANSFER: (INITIAL, "closed", "partly_open", "pulled_closed", "pulled_partly_open"),
}
PHASE_ACTIONS: Final[dict[str, tuple[str, ...]]] = {
    START: (WAIT, GO_TO_HUMAN),
    APPROACH: (DROP, SERVE),
    TRANSFER: (WAIT, OPEN_PARTIAL, OPEN_FULL),
}
#: the phase an action leads to (None: the robot's part has ended, the next state is final)
NEXT_PHASE: Final[dict[tuple[str, str], str | None]] = {
    (START, WAIT): START,
    (START, GO_TO_HUMAN): APPROACH,
    (APPROACH, DROP): TRANSFER,
    (APPROACH, SERVE): TRANSFER,
    (TRANSFER, WAIT): TRANSFER,
    (TRANSFER, OPEN_PARTIAL): TRANSFER,
    (TRANSFER, OPEN_FULL): None,
}

#: the flat learner chooses among the seven actions in every state; `wait` is one action there
FLAT_ACTIONS: Final[tuple[str, ...]] = (
    WAIT,
    GO_TO_HUMAN,
    DROP,
    SERVE,
    OPEN_PARTIAL,
    OPEN_FULL,
    "wait_transfer",
)


@dataclass(frozen=True, slots=True)
class Observation:
    """The four binary variables the robot observes, plus whether any has changed yet."""

    hand_in_ws: bool
    palm_up: bool
    displaced: bool
    partly_open: bool
    initial: bool = False  # no variable has changed since the episode began

    def bits(self) -> tuple[bool, bool, bool, bool]:
        return (self.hand_in_ws, self.palm_up, self.displaced, self.partly_open)

    def as_dict(self) -> dict[str, bool]:
        return {
            "hand_in_ws": self.hand_in_ws,
            "palm_up": self.palm_up,
            "displaced": self.displaced,
            "partly_open": self.partly_open,
            "initial": self.initial,
        }


_OBSERVATIONS: dict[tuple[object, ...], Observation] = {}


def observation(
    hand_in_ws: object,
    palm_up: object,
    displaced: object,
    partly_open: object,
    initial: object = False,
) -> Observation:
    """The Observation of these values: one shared (frozen) instance per combination, since
    the episode loop asks for the same few thousands of times. Any truth values (a physics
    world's numpy bools too: typed `object`, which the compiled build checks nothing of)."""
    key = (hand_in_ws, palm_up, displaced, partly_open, initial)
    obs = _OBSERVATIONS.get(key)
    if obs is None:
        obs = _OBSERVATIONS[key] = Observation(*(bool(v) for v in key))
    return obs


def phase_state(phase: str, obs: Observation, initial_rows: bool = True) -> str:
    """The state name a phase's table sees for an observation (docs/method.md section 3)."""
    if initial_rows and obs.initial:
        return INITIAL
    if phase == START:
        return "in_ws" if obs.hand_in_ws else "out_ws"
    if phase == APPROACH:
        return "palm_up" if obs.palm_up else "palm_down"
    if phase == TRANSFER:
        if obs.displaced:
            return "pulled_partly_open" if obs.partly_open else "pulled_closed"
        return "partly_open" if obs.partly_open else "closed"
    if phase == FLAT:
        return flat_state(obs)
    raise ValueError(f"unknown phase {phase!r}; allowed: {', '.join(PHASES + (FLAT,))}")


def flat_state(obs: Observation) -> str:
    """The flat table's state: the names of the true variables joined by '+', or 'none'."""
    names = [name for name, bit in zip(VARIABLES, obs.bits()) if bit]
    return "+".join(names) if names else "none"


FLAT_STATES: Final[tuple[str, ...]] = tuple(
    flat_state(Observation(*bits)) for bits in product((False, True), repeat=4)
)


@dataclass(frozen=True, slots=True)
class TableShape:
    """Rows (states) and columns (actions) of every phase's Q-table."""

    phases: tuple[str, ...]
    states: dict[str, tuple[str, ...]]
    actions: dict[str, tuple[str, ...]]

    @property
    def size(self) -> int:
        return sum(len(self.states[p]) * len(self.actions[p]) for p in self.phases)

    def entries(self) -> list[tuple[str, str, str]]:
        """Every (phase, state, action) in table order."""
        return [(p, s, a) for p in self.phases for s in self.states[p] for a in self.actions[p]]


def decomposed_shape(initial_rows: bool = True) -> TableShape:
    """The phase-decomposed tables: 27 Q-values with the initial rows, 20 without."""
    states = {p: tuple(s for s in PHASE_STATES[p] if initial_rows or s != INITIAL) for p in PHASES}
    return TableShape(PHASES, states, dict(PHASE_ACTIONS))


def flat_shape() -> TableShape:
    """The flat table over the four variables and seven actions: 2^4 x 7 = 112 Q-values."""
    return TableShape((FLAT,), {FLAT: FLAT_STATES}, {FLAT: FLAT_ACTIONS})


def merged_first_two_phases_sizes() -> tuple[int, int]:
    """Thesis Tables I-II: phases 1 and 2 over (hand_in_ws, palm_up): 12 flat vs 8 decomposed."""
    flat = 2 * 2 * 3  # four states x {wait, serve, drop}
    decomposed = (
        2 * 2 + 2 * 2
    )  # {out_ws, in_ws} x {wait, go} + {palm_up, palm_down} x {drop, serve}
    return flat, decomposed


def physical_action(action: str) -> str:
    """The motion an action names; the flat table's second wait is the same wait."""
    return WAIT if action == "wait_transfer" else action
