"""One episode as a state machine over a World and an Agent: steps, rewards, outcome, labels.

METHOD.md sections 3-5 and DESIGN.md "One episode, in time". The episode does not know which
world it runs in: the event-level simulation, PyBullet and the real robot are all driven
through the World seam and judged by the one `detect()`.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any, Final, Protocol as TypingProtocol

from colearn_cli.core.agent import QLearner
from colearn_cli.core.protocol import Protocol
from colearn_cli.core.signals import (
    BUTTON,
    HUMAN_HAND,
    DetectRules,
    Detection,
    Signals,
    detect,
    is_dropped,
    is_success,
)
from colearn_cli.core.spaces import FINAL, OPEN_FULL, WAIT, Observation, phase_state, physical_action
from colearn_cli.core.world import World, WorldError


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

#: how long the button stage may last before the runner gives up waiting (a live person)
BUTTON_STAGE_LIMIT_S: Final = 24 * 3600.0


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


@dataclass(frozen=True)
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
    def __call__(self, kind: str, payload: dict[str, Any]) -> None: ...


@dataclass(frozen=True, slots=True)
class Rewards:
    success: float = 10.0
    failure: float = -10.0
    step: float = -1.0
    shared: bool = True  # robot reward includes the seconds left (the shared score)

    @classmethod
    def from_protocol(cls, p: Protocol) -> Rewards:
        return cls(p.success_reward, p.failure_reward, p.step_penalty, p.reward == "shared")

    def score(self, success: bool, seconds_left: float) -> float:
        """The score the human sees (METHOD.md section 1)."""
        return self.success + seconds_left if success else self.failure

    def terminal(self, success: bool, seconds_left: float) -> float:
        """The terminal reward of the robot (added to the step penalty of the last step)."""
        if not success:
            return self.failure
        return self.success + (seconds_left if self.shared else 0.0)


def label_strategy(last_action: str, at_decision: Observation, partly_open_at_end: bool) -> str | None:
    """Strategy of a success from the last phase-3 state-action pair (METHOD.md section 4).

    S1/S2 look at `displaced` when open_full was chosen; S3 is an object that left the hand
    while the last action was not open_full, the hand partly open (by then, or before).
    """
    if last_action == OPEN_FULL:
        return S2 if at_decision.displaced else S1
    if at_decision.partly_open or partly_open_at_end:
        return S3
    return None  # the object left a closed hand: no strategy of the thesis fits


def label_liability(cause: str, det: Detection, human_touched: bool, robot_released: bool) -> str:
    """Relative liability of a failure (METHOD.md section 4)."""
    if cause == TIMEOUT:
        return ROBOT if (det.hand_in_ws or det.displaced) else HUMAN
    if cause == DROPPED:
        return ROBOT if (robot_released and not human_touched) else HUMAN
    return HUMAN  # secondary-task mistakes and anything else


class _Watch:
    """The `until` condition of one advance; it also sees every intermediate signal."""

    __slots__ = ("rules", "deadline", "abort", "phase", "state", "mode", "initial_bits",
                 "changed", "human_touched", "robot_held", "aborted", "initial_rows")

    def __init__(self, rules: DetectRules, deadline: float, abort: Callable[[], str | None] | None,
                 initial_bits: tuple[bool, ...], initial_rows: bool) -> None:
        self.rules = rules
        self.deadline = deadline
        self.abort = abort
        self.phase = ""
        self.state = ""
        self.mode = "motion"
        self.initial_bits = initial_bits
        self.changed = False
        self.human_touched = False  # human contact since the robot last held the object alone
        self.robot_held = True
        self.aborted: str | None = None
        self.initial_rows = initial_rows

    def __call__(self, sig: Signals) -> bool:
        det = detect(sig, self.rules)
        if not self.changed and det.bits() != self.initial_bits:
            self.changed = True
        contacts = sig.object_contacts
        if det.object_state in ("held_by_robot",):
            self.human_touched = HUMAN_HAND in contacts
        elif HUMAN_HAND in contacts:
            self.human_touched = True
        if self.abort is not None:
            cause = self.abort()
            if cause:
                self.aborted = cause
                return True
        if is_success(det) or is_dropped(det) or sig.task.failed or sig.t >= self.deadline - 1e-9:
            return True
        if self.mode == "motion":
            return sig.motion_done
        if self.mode == "wait":
            obs = det.observation(not self.changed)
            return phase_state(self.phase, obs, self.initial_rows) != self.state
        return False  # "release": the robot's part is over, only the end stops the advance


def run_episode(
    world: World,
    agent: QLearner,
    protocol: Protocol,
    rules: DetectRules,
    emit: EpisodeListener | None = None,
    abort: Callable[[], str | None] | None = None,
) -> EpisodeResult:
    """Run one episode to its end and learn from it (unless it is aborted).

    `abort()` is polled at every instant the world reports; a non-empty cause aborts the
    episode: the world stops, nothing is learned (Q and traces are restored), and the result
    is kept as aborted. A WorldError from the world aborts the same way.
    """
    rewards = Rewards.from_protocol(protocol)
    initial_rows = getattr(agent, "initial_rows", False)
    q_before = agent.q.copy()
    eps_before = agent.epsilon
    sig = world.reset()
    t_reset = sig.t
    steps: list[Step] = []

    def aborted_result(cause: str, t_start: float, t_now: float) -> EpisodeResult:
        world.stop()
        agent.q[:] = q_before
        agent.e.fill(0.0)
        res = EpisodeResult(
            ABORTED, None, None, 0.0, max(0.0, t_now - t_start), None, None, f"aborted: {cause}",
            tuple(steps), eps_before, agent.epsilon, t_reset, t_start, t_now,
            getattr(getattr(world, "human", None), "strategy", None), _prefs(agent),
        )
        if emit:
            emit("episode_end", {"result": res})
        return res

    # 1-2. the button stage: the episode clock starts when the button is released
    button_abort: list[str] = []

    def button_done(s: Signals) -> bool:
        if abort is not None:
            cause = abort()
            if cause:
                button_abort.append(cause)
                return True
        return s.task.stage != BUTTON

    if emit:
        emit("button_stage", {"t": sig.t})
    try:
        sig = world.advance(button_done, BUTTON_STAGE_LIMIT_S)
    except WorldError as exc:
        return aborted_result(exc.cause, world.now(), world.now())
    if button_abort:
        return aborted_result(button_abort[0], sig.t, sig.t)
    t0 = sig.t
    deadline = t0 + protocol.episode_seconds
    agent.begin_episode()
    det = detect(sig, rules)
    watch = _Watch(rules, deadline, abort, det.bits(), initial_rows)
    watch.human_touched = HUMAN_HAND in sig.object_contacts
    phase = agent.first_phase()
    if emit:
        emit("episode_start", {"t0": t0, "deadline": deadline})

    while True:
        det = detect(sig, rules)
        if not watch.changed and det.bits() != watch.initial_bits:
            watch.changed = True
        obs = det.observation(not watch.changed)
        state = phase_state(phase, obs, initial_rows)
        choice = agent.choose(phase, state)
        t_dec = sig.t
        if emit:
            emit("decision", {"phase": phase, "state": state, "choice": choice, "t": t_dec - t0,
                              "observation": obs})
        nxt = agent.next_phase(phase, choice.action)
        motion = physical_action(choice.action)
        world.start(motion)
        watch.phase, watch.state = phase, state
        watch.mode = "wait" if motion == WAIT else ("release" if nxt is None else "motion")
        left = max(0.0, deadline - sig.t)
        timeout = min(protocol.decision_timeout_s, left) if motion == WAIT else left
        try:
            sig = world.advance(watch, timeout)
        except WorldError as exc:
            return aborted_result(exc.cause, t0, world.now())
        if watch.aborted:
            return aborted_result(watch.aborted, t0, sig.t)

        det = detect(sig, rules)
        if not watch.changed and det.bits() != watch.initial_bits:
            watch.changed = True
        seconds_left = max(0.0, deadline - sig.t)
        end_cause = None
        if is_success(det):
            end_cause = CAUGHT_OR_TAKEN
        elif is_dropped(det):
            end_cause = DROPPED
        elif sig.task.failed:
            end_cause = SECONDARY_TASK
        elif sig.t >= deadline - 1e-9:
            end_cause = TIMEOUT
            seconds_left = 0.0
        done = end_cause is not None
        success = end_cause == CAUGHT_OR_TAKEN
        reward = rewards.step
        if done:
            reward += rewards.terminal(success, seconds_left)
            next_phase = next_state = FINAL
        else:
            next_phase = nxt if nxt is not None else phase
            next_state = phase_state(next_phase, det.observation(not watch.changed), initial_rows)
        delta = agent.update(phase, state, choice.action, reward,
                             None if done else next_phase, None if done else next_state, done)
        step = Step(len(steps) + 1, phase, state, choice.action, choice.explored, choice.epsilon,
                    reward, next_phase, next_state, done, t_dec - t0, sig.t - t0, delta, obs)
        steps.append(step)
        if emit:
            emit("step", {"step": step})
        if done:
            break
        phase = next_phase

    last = steps[-1]
    strategy = label_strategy(last.action, last.observation, det.partly_open) if success else None
    released = any(s.action in (OPEN_FULL, "open_partial") for s in steps)
    liability = None if success else label_liability(end_cause, det, watch.human_touched, released)
    score = rewards.score(success, seconds_left)
    eps_after = agent.end_episode(success)
    world.end_episode(score)
    res = EpisodeResult(
        SUCCESS if success else FAILURE, score, rewards.terminal(success, seconds_left),
        seconds_left, sig.t - t0, strategy, liability, end_cause, tuple(steps), eps_before,
        eps_after, t_reset, t0, sig.t, getattr(getattr(world, "human", None), "strategy", None),
        _prefs(agent),
    )
    if emit:
        emit("episode_end", {"result": res})
    return res


def _prefs(agent: QLearner) -> dict[str, float | None]:
    if not agent.decomposed:
        return {"palm_up": None, "palm_down": None}
    return {"palm_up": agent.preference("palm_up"), "palm_down": agent.preference("palm_down")}


def score_for(success: bool, seconds_left: float, protocol: Protocol) -> float:
    """The shared score (success 10 + seconds left, failure -10) under a protocol."""
    return Rewards.from_protocol(protocol).score(success, seconds_left)
