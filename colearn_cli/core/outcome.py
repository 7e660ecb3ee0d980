"""An episode's outcome: the result and its steps, the rewards and score, the strategy and
liability labels (docs/method.md sections 1 and 4).

core/episode.py runs the episode and fills these in; the store, the export and the report read
them. Nothing here moves a world: it is the vocabulary of what happened.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any, Final
from typing import Protocol as TypingProtocol

from colearn_cli.core.protocol import Protocol
from colearn_cli.core.records import fast_init
from colearn_cli.core.signals import Detection
from colearn_cli.core.spaces import OPEN_FULL, Observation

SUCCESS: Final = "success"
FAILURE: Final = "failure"
ABORTED: Final = "aborted"
ROBOT: Final = "robot"
HUMAN: Final = "human"
S1: Final = "S1"
S2: Final = "S2"
S3: Final = "S3"

# why an episode ended
CAUGHT_OR_TAKEN: Final = "handed_over"
DROPPED: Final = "dropped"
TIMEOUT: Final = "timeout"
SECONDARY_TASK: Final = "secondary_task"


@fast_init
@dataclass(frozen=True, slots=True)
class Step:
    """One decision and its consequence: (phase, state, action, reward, next phase, next state)."""

    index: int  # 1-based within the episode
    phase: str
    state: str
    action: str
    explored: bool
    epsilon: float
    reward: float
    next_phase: str  # FINAL when done
    next_state: str  # FINAL when done
    done: bool
    t_start: float  # episode clock seconds at the decision
    t_end: float
    delta: float
    observation: Observation


@fast_init
@dataclass(frozen=True, slots=True)
class EpisodeResult:
    outcome: str  # success | failure | aborted
    score: float | None  # the shared score both see: 10 + seconds left, or -10; None if aborted
    robot_reward: float | None  # the terminal reward the robot learned from
    seconds_left: float
    duration_s: float  # episode clock seconds used
    strategy: str | None  # S1 | S2 | S3 for a success
    liability: str | None  # robot | human for a failure
    end_cause: str
    steps: tuple[Step, ...]
    epsilon_before: float
    epsilon_after: float
    t_reset: float  # world time at reset
    t_start: float  # world time when the episode clock started (button released)
    t_end: float
    human_strategy: str | None = None
    preference: dict[str, float | None] = field(default_factory=dict)

    @property
    def success(self) -> bool:
        return self.outcome == SUCCESS


class EpisodeListener(TypingProtocol):
    def __call__(self, kind: str, payload: dict[str, Any], /) -> None: ...


@dataclass(frozen=True, slots=True)
class Rewards:
    success: float = 10.0
    failure: float = -10.0
    step: float = -1.0
    shared: bool = True  # robot reward includes the seconds left (the shared score)

    @classmethod
    def from_protocol(cls, p: Protocol) -> Rewards:
        last = _last_rewards
        if last and last[0][0] is p:  # every episode of a study asks again with one protocol
            return last[0][1]
        rewards = cls(p.success_reward, p.failure_reward, p.step_penalty, p.reward == "shared")
        _last_rewards[:] = [(p, rewards)]
        return rewards

    def score(self, success: bool, seconds_left: float) -> float:
        """The score the human sees (docs/method.md section 1)."""
        return self.success + seconds_left if success else self.failure

    def terminal(self, success: bool, seconds_left: float) -> float:
        """The terminal reward of the robot (added to the step penalty of the last step)."""
        if not success:
            return self.failure
        return self.success + (seconds_left if self.shared else 0.0)


#: the last protocol Rewards.from_protocol was asked about, and its answer (one entry, so a
#: worker that meets thousands of protocols keeps none of them alive)
_last_rewards: list[tuple[Protocol, Rewards]] = []


def label_strategy(
    last_action: str, at_decision: Observation, partly_open_at_end: bool
) -> str | None:
    """Strategy of a success from the last phase-3 state-action pair (docs/method.md section 4).

    S1/S2 look at `displaced` when open_full was chosen; S3 is an object that left the hand
    while the last action was not open_full, the hand partly open (by then, or before).
    """
    if last_action == OPEN_FULL:
        return S2 if at_decision.displaced else S1
    if at_decision.partly_open or partly_open_at_end:
        return S3
    return None  # the object left a closed hand: no strategy of the thesis fits


def label_liability(cause: str, det: Detection, human_touched: bool, robot_released: bool) -> str:
    """Relative liability of a failure (docs/method.md section 4)."""
    if cause == TIMEOUT:
        return ROBOT if (det.hand_in_ws or det.displaced) else HUMAN
    if cause == DROPPED:
        return ROBOT if (robot_released and not human_touched) else HUMAN
    return HUMAN  # secondary-task mistakes and anything else
