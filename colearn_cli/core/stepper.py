"""The episode stepper: one episode's stages over a World, decision by decision.

`EpisodeStepper` resets the world, waits for the button, and for each decision starts the
chosen action's motion and advances the world until the phase ends (`_Watch`, which runs the
one `detect()` once per Signals object); it keeps the timers a protocol asks for (set_off_s,
hold_open_s) and works out the episode's end. core/episode.py's `run_episode` drives it with
the agent; the Gymnasium environment (sweeps/gym.py) drives it with an outside policy.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from typing import Final

from colearn_cli.core.outcome import (
    CAUGHT_OR_TAKEN,
    DROPPED,
    SECONDARY_TASK,
    TIMEOUT,
    Rewards,
    label_liability,
    label_strategy,
)
from colearn_cli.core.protocol import Protocol
from colearn_cli.core.records import fast_init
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

#: how long the button stage may last before the runner gives up waiting (a live person)
BUTTON_STAGE_LIMIT_S: Final = 24 * 3600.0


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
        if sig is self.seen:  # self.detection(sig), inline: this runs at every instant
            det: Detection = self.det  # type: ignore[assignment]
        else:
            det = detect(sig, self.rules)
            if not self.changed and det.bits() != self.initial_bits:
                self.changed = True
            self.seen, self.det = sig, det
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

    def quiet(self, t: float) -> bool:
        """`self(sig)` for an instant at time `t` whose signals are the last ones this saw,
        but for the time (core/world.py, Quiet). The last ones stopped nothing (or the advance
        would have ended there), so of all the checks only the abort and the clock are left:
        the abort is polled as at every instant, and the same deadline applies."""
        if self.abort is not None:
            cause = self.abort()
            if cause:
                self.aborted = cause
                return True
        return t >= self.deadline - 1e-9


#: object states that end an episode: success (is_success) and the object dropped (is_dropped)
_ENDS: Final = frozenset({HELD_BY_HUMAN, ON_FLOOR})


def _timing(p: Protocol) -> tuple[float, float, float, float]:
    """(decision_timeout_s, set_off_s, hold_open_s, episode_seconds) of a protocol; every
    episode of a study asks again with one protocol, so the last answer is kept (one entry,
    like Rewards.from_protocol's)."""
    last = _last_timing
    if last and last[0][0] is p:
        return last[0][1]
    timing = (p.decision_timeout_s, p.set_off_s, p.hold_open_s, p.episode_seconds)
    _last_timing[:] = [(p, timing)]
    return timing


_last_timing: list[tuple[Protocol, tuple[float, float, float, float]]] = []


@fast_init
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


@fast_init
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
        # read at every decision: plain attributes, not the protocol's dictionary lookups
        (self._decision_timeout_s, self._set_off_s, self._hold_open_s, self._episode_s) = _timing(
            protocol
        )

    def _hold_before(self, motion: str, t: float) -> float:
        """Seconds the robot keeps still before `motion` may begin: the protocol's set_off_s
        (measured on the episode clock) and hold_open_s (from reaching the handover pose)."""
        if motion == GO_TO_HUMAN:
            return max(0.0, self.t0 + self._set_off_s - t)
        if motion in (OPEN_PARTIAL, OPEN_FULL) and self.at_pose_t is not None:
            return max(0.0, self.at_pose_t + self._hold_open_s - t)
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
        self.deadline = self.t0 + self._episode_s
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
                timeout = min(self._decision_timeout_s, left) if motion == WAIT else left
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
