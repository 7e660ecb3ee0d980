"""One episode as a state machine over a World and an Agent: steps, rewards, outcome, labels.

METHOD.md sections 3-5 and DESIGN.md "One episode, in time". The episode does not know which
world it runs in: the event-level simulation, PyBullet and the real robot are all driven
through the World seam and judged by the one `detect()`.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any, Final
from typing import Protocol as TypingProtocol

from colearn_cli.core.agent import QLearner
from colearn_cli.core.protocol import Protocol
from colearn_cli.core.signals import (
    BUTTON,
    HELD_BY_HUMAN,
    HELD_BY_ROBOT,
    HUMAN_HAND,
    ON_FLOOR,
    Detection,
    DetectRules,
    Signals,
    detect,
    is_dropped,
    is_success,
)
from colearn_cli.core.spaces import (
    DROP,
    FINAL,
    GO_TO_HUMAN,
    OPEN_FULL,
    OPEN_PARTIAL,
    SERVE,
    WAIT,
    Observation,
    phase_state,
    physical_action,
)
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
        """The score the human sees (METHOD.md section 1)."""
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
    """The `until` condition of one advance; it also sees every intermediate signal.

    A world hands the same Signals object back until something changes (the event world
    between events, every world while nothing moved), so the detection and what follows from
    it are worked out once per Signals object: looking twice at one instant changes nothing.
    """

    __slots__ = (
        "rules",
        "deadline",
        "abort",
        "phase",
        "state",
        "mode",
        "initial_bits",
        "changed",
        "human_touched",
        "aborted",
        "initial_rows",
        "seen",
        "det",
        "touched_at",
    )

    def __init__(
        self,
        rules: DetectRules,
        deadline: float,
        abort: Callable[[], str | None] | None,
        initial_bits: tuple[bool, ...],
        initial_rows: bool,
    ) -> None:
        self.rules = rules
        self.deadline = deadline
        self.abort = abort
        self.phase = ""
        self.state = ""
        self.mode = "motion"
        self.initial_bits = initial_bits
        self.changed = False
        self.human_touched = False  # human contact since the robot last held the object alone
        self.aborted: str | None = None
        self.initial_rows = initial_rows
        self.seen: Signals | None = None  # the last Signals detected, and its detection
        self.det: Detection | None = None
        self.touched_at: Signals | None = None  # the last Signals human_touched looked at

    def detection(self, sig: Signals) -> Detection:
        """detect(sig), and whether any variable has changed since the episode began."""
        if sig is self.seen:
            return self.det  # type: ignore[return-value]
        det = detect(sig, self.rules)
        if not self.changed and det.bits() != self.initial_bits:
            self.changed = True
        self.seen, self.det = sig, det
        return det

    def __call__(self, sig: Signals) -> bool:
        det = self.detection(sig)
        if sig is not self.touched_at:
            self.touched_at = sig
            contacts = sig.object_contacts
            if det.object_state == HELD_BY_ROBOT:
                self.human_touched = HUMAN_HAND in contacts
            elif HUMAN_HAND in contacts:
                self.human_touched = True
        if self.abort is not None:
            cause = self.abort()
            if cause:
                self.aborted = cause
                return True
        # the end (is_success, is_dropped, the secondary task, the clock) stops every advance
        if det.object_state in _ENDS or sig.task.failed or sig.t >= self.deadline - 1e-9:
            return True
        if self.mode == "motion":
            return sig.motion_done
        if self.mode == "wait":
            obs = det.observation(not self.changed)
            return phase_state(self.phase, obs, self.initial_rows) != self.state
        # "release": the robot's part is over; "hold": the robot keeps still before an action
        # (set_off_s, hold_open_s). Only the end stops the advance.
        return False


#: object states that end an episode: success (is_success) and the object dropped (is_dropped)
_ENDS: Final = frozenset({HELD_BY_HUMAN, ON_FLOOR})


@dataclass(frozen=True, slots=True)
class Transition:
    """What one action led to (the agent-free half of a Step)."""

    reward: float
    done: bool
    next_phase: str  # FINAL when done
    next_state: str  # FINAL when done
    t_start: float  # episode clock seconds at the decision
    t_end: float
    end_cause: str | None


@dataclass(frozen=True, slots=True)
class EpisodeEnd:
    """The outcome of a finished (not aborted) episode and its labels."""

    success: bool
    score: float  # the shared score the human sees
    robot_reward: float  # the terminal reward the robot learned from
    seconds_left: float
    duration_s: float
    strategy: str | None
    liability: str | None
    end_cause: str


class EpisodeStepper:
    """One episode, one decision at a time, with the decisions made outside.

    `run_episode` drives it with a QLearner; the Gymnasium environment (colearn_cli.sweeps.gym) with
    any agent. Use: `reset()`, `wait_for_button()`, then `decision()` / `act(action)` until a
    transition is done, then `end()`. After an abort (`aborted` is set) the episode is over.
    """

    def __init__(
        self,
        world: World,
        protocol: Protocol,
        rules: DetectRules,
        *,
        first_phase: str,
        next_phase: Callable[[str, str], str | None],
        initial_rows: bool,
        abort: Callable[[], str | None] | None = None,
    ) -> None:
        self.world = world
        self.protocol = protocol
        self.rules = rules
        self.rewards = Rewards.from_protocol(protocol)
        self.first_phase = first_phase
        self.next_phase_of = next_phase
        self.initial_rows = initial_rows
        self.abort = abort
        self.phase = first_phase
        self.sig: Signals | None = None
        self.t_reset = self.t0 = self.deadline = 0.0
        self.watch: _Watch | None = None
        self.det: Detection | None = None
        self.observation: Observation | None = None
        self.state = ""
        self.aborted: str | None = None
        self.abort_t_start = self.abort_t_now = 0.0
        self.released = False  # the robot opened its hand (partly or fully) at some step
        self.last_action = ""
        self.last_observation: Observation | None = None
        self.end_cause: str | None = None
        self.seconds_left = 0.0
        self.went_to_human = False
        self.at_pose_t: float | None = None  # world time the robot reached the handover pose

    def _hold_before(self, motion: str, t: float) -> float:
        """Seconds the robot keeps still before `motion` may begin: the protocol's set_off_s
        (measured on the episode clock) and hold_open_s (from reaching the handover pose)."""
        p = self.protocol
        if motion == GO_TO_HUMAN:
            set_off: float = max(0.0, self.t0 + p.set_off_s - t)
            return set_off
        if motion in (OPEN_PARTIAL, OPEN_FULL) and self.at_pose_t is not None:
            hold_open: float = max(0.0, self.at_pose_t + p.hold_open_s - t)
            return hold_open
        return 0.0

    def _ended(self, sig: Signals) -> bool:
        det = detect(sig, self.rules)
        return (
            is_success(det) or is_dropped(det) or sig.task.failed or sig.t >= self.deadline - 1e-9
        )

    def _abort(self, cause: str, t_start: float, t_now: float) -> None:
        self.world.stop()
        self.aborted = cause
        self.abort_t_start, self.abort_t_now = t_start, t_now

    def reset(self) -> Signals | None:
        """1. The robot home with the object, the button stage begins. None if the world
        failed on the way (a lost bridge, a watchdog stop): the episode is aborted."""
        try:
            self.sig = sig = self.world.reset()
        except WorldError as exc:
            now = self.world.now()
            self.t_reset = now
            self._abort(exc.cause, now, now)
            return None
        self.t_reset = sig.t
        return sig

    def wait_for_button(self) -> bool:
        """2. Until the button is released: the episode clock starts. False if aborted."""
        abort = self.abort
        button_abort: list[str] = []

        def button_done(s: Signals) -> bool:
            if abort is not None:
                cause = abort()
                if cause:
                    button_abort.append(cause)
                    return True
            return s.task.stage != BUTTON

        try:
            sig = self.world.advance(button_done, BUTTON_STAGE_LIMIT_S)
        except WorldError as exc:
            now = self.world.now()
            self._abort(exc.cause, now, now)
            return False
        if button_abort:
            self._abort(button_abort[0], sig.t, sig.t)
            return False
        self.sig = sig
        self.t0 = sig.t
        self.deadline = self.t0 + self.protocol.episode_seconds
        det = detect(sig, self.rules)
        self.watch = _Watch(self.rules, self.deadline, abort, det.bits(), self.initial_rows)
        self.watch.human_touched = HUMAN_HAND in sig.object_contacts
        self.phase = self.first_phase
        return True

    def decision(self) -> tuple[str, str, Observation]:
        """The phase, the state and the observation the next decision is made in."""
        assert self.sig is not None and self.watch is not None
        watch = self.watch
        det = watch.detection(self.sig)
        self.observation = obs = det.observation(not watch.changed)
        self.state = phase_state(self.phase, obs, self.initial_rows)
        return self.phase, self.state, obs

    def act(self, action: str) -> Transition | None:
        """3-5. Execute one action until the next decision or the end; None if aborted."""
        assert self.sig is not None and self.watch is not None and self.observation is not None
        world, watch = self.world, self.watch
        phase, state, sig = self.phase, self.state, self.sig
        t_dec = sig.t
        nxt = self.next_phase_of(phase, action)
        motion = physical_action(action)
        watch.phase, watch.state = phase, state
        hold = self._hold_before(motion, sig.t)
        try:
            if hold > 0:
                watch.mode = "hold"
                sig = world.advance(watch, min(hold, max(0.0, self.deadline - sig.t)))
            if not watch.aborted and not (hold > 0 and self._ended(sig)):
                world.start(motion)
                watch.mode = "wait" if motion == WAIT else ("release" if nxt is None else "motion")
                left = max(0.0, self.deadline - sig.t)
                timeout = min(self.protocol.decision_timeout_s, left) if motion == WAIT else left
                sig = world.advance(watch, timeout)
        except WorldError as exc:
            self._abort(exc.cause, self.t0, world.now())
            return None
        if watch.aborted:
            self._abort(watch.aborted, self.t0, sig.t)
            return None
        if motion == GO_TO_HUMAN:
            self.went_to_human = True
        elif motion in (DROP, SERVE) and self.went_to_human and sig.motion_done:
            self.at_pose_t = sig.t
        self.sig = sig
        self.det = det = watch.detection(sig)
        seconds_left = max(0.0, self.deadline - sig.t)
        end_cause = None
        if is_success(det):
            end_cause = CAUGHT_OR_TAKEN
        elif is_dropped(det):
            end_cause = DROPPED
        elif sig.task.failed:
            end_cause = SECONDARY_TASK
        elif sig.t >= self.deadline - 1e-9:
            end_cause = TIMEOUT
            seconds_left = 0.0
        done = end_cause is not None
        reward = self.rewards.step
        self.last_action, self.last_observation = action, self.observation
        self.released = self.released or action in (OPEN_FULL, "open_partial")
        if done:
            reward += self.rewards.terminal(end_cause == CAUGHT_OR_TAKEN, seconds_left)
            next_phase = next_state = FINAL
            self.end_cause, self.seconds_left = end_cause, seconds_left
        else:
            next_phase = nxt if nxt is not None else phase
            next_state = phase_state(
                next_phase, det.observation(not watch.changed), self.initial_rows
            )
            self.phase = next_phase
        return Transition(
            reward, done, next_phase, next_state, t_dec - self.t0, sig.t - self.t0, end_cause
        )

    def end(self) -> EpisodeEnd:
        """6. The labels of the finished episode; the world (its human) learns the score."""
        assert self.end_cause is not None and self.det is not None and self.watch is not None
        assert self.sig is not None and self.last_observation is not None
        success = self.end_cause == CAUGHT_OR_TAKEN
        det = self.det
        strategy = (
            label_strategy(self.last_action, self.last_observation, det.partly_open)
            if success
            else None
        )
        liability = (
            None
            if success
            else label_liability(self.end_cause, det, self.watch.human_touched, self.released)
        )
        score = self.rewards.score(success, self.seconds_left)
        self.world.end_episode(score)
        return EpisodeEnd(
            success,
            score,
            self.rewards.terminal(success, self.seconds_left),
            self.seconds_left,
            self.sig.t - self.t0,
            strategy,
            liability,
            self.end_cause,
        )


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
    stepper = EpisodeStepper(
        world,
        protocol,
        rules,
        first_phase=agent.first_phase(),
        next_phase=agent.next_phase,
        initial_rows=getattr(agent, "initial_rows", False),
        abort=abort,
    )
    q_before = agent.q.copy()
    eps_before = agent.epsilon
    sig = stepper.reset()
    steps: list[Step] = []

    def aborted_result() -> EpisodeResult:
        agent.q[:] = q_before
        agent.e.fill(0.0)
        t_start, t_now = stepper.abort_t_start, stepper.abort_t_now
        res = EpisodeResult(
            ABORTED,
            None,
            None,
            0.0,
            max(0.0, t_now - t_start),
            None,
            None,
            f"aborted: {stepper.aborted}",
            tuple(steps),
            eps_before,
            agent.epsilon,
            stepper.t_reset,
            t_start,
            t_now,
            getattr(getattr(world, "human", None), "strategy", None),
            _prefs(agent),
        )
        if emit:
            emit("episode_end", {"result": res})
        return res

    # 1-2. the button stage: the episode clock starts when the button is released
    if sig is None:
        return aborted_result()
    if emit:
        emit("button_stage", {"t": sig.t})
    if not stepper.wait_for_button():
        return aborted_result()
    agent.begin_episode()
    if emit:
        emit("episode_start", {"t0": stepper.t0, "deadline": stepper.deadline})

    while True:
        phase, state, obs = stepper.decision()
        choice = agent.choose(phase, state)
        if emit:
            assert stepper.sig is not None
            emit(
                "decision",
                {
                    "phase": phase,
                    "state": state,
                    "choice": choice,
                    "t": stepper.sig.t - stepper.t0,
                    "observation": obs,
                },
            )
        tr = stepper.act(choice.action)
        if tr is None:
            return aborted_result()
        delta = agent.update(
            phase,
            state,
            choice.action,
            tr.reward,
            None if tr.done else tr.next_phase,
            None if tr.done else tr.next_state,
            tr.done,
        )
        step = Step(
            len(steps) + 1,
            phase,
            state,
            choice.action,
            choice.explored,
            choice.epsilon,
            tr.reward,
            tr.next_phase,
            tr.next_state,
            tr.done,
            tr.t_start,
            tr.t_end,
            delta,
            obs,
        )
        steps.append(step)
        if emit:
            emit("step", {"step": step})
        if tr.done:
            break

    eps_after = agent.end_episode(stepper.end_cause == CAUGHT_OR_TAKEN)
    end = stepper.end()
    assert stepper.sig is not None
    res = EpisodeResult(
        SUCCESS if end.success else FAILURE,
        end.score,
        end.robot_reward,
        end.seconds_left,
        end.duration_s,
        end.strategy,
        end.liability,
        end.end_cause,
        tuple(steps),
        eps_before,
        eps_after,
        stepper.t_reset,
        stepper.t0,
        stepper.sig.t,
        getattr(getattr(world, "human", None), "strategy", None),
        _prefs(agent),
    )
    if emit:
        emit("episode_end", {"result": res})
    return res


def _prefs(agent: QLearner) -> dict[str, float | None]:
    if not agent.decomposed:
        return {"palm_up": None, "palm_down": None}
    return {"palm_up": agent.preference("palm_up"), "palm_down": agent.preference("palm_down")}
