"""One episode as a state machine over a World and an Agent: steps, rewards, outcome, labels.

docs/method.md sections 3-5 and ARCHITECTURE.md "One episode, from a key press to a CSV row".
The episode does not know which world it runs in: the event-level simulation, PyBullet and
the real robot are all driven through the World seam and judged by the one `detect()`. What an episode yields (the result,
its steps, rewards and labels) is in core/outcome.py, the stages over the world in
core/stepper.py.
"""

from __future__ import annotations

from collections.abc import Callable

from colearn_cli.core.agent import QLearner
from colearn_cli.core.outcome import (
    ABORTED,
    CAUGHT_OR_TAKEN,
    DROPPED,
    FAILURE,
    HUMAN,
    ROBOT,
    S1,
    S2,
    S3,
    SECONDARY_TASK,
    SUCCESS,
    TIMEOUT,
    EpisodeListener,
    EpisodeResult,
    Rewards,
    Step,
    label_liability,
    label_strategy,
)
from colearn_cli.core.protocol import Protocol
from colearn_cli.core.signals import (
    DetectRules,
)
from colearn_cli.core.stepper import BUTTON_STAGE_LIMIT_S, EpisodeEnd, EpisodeStepper, Transition
from colearn_cli.core.world import World

__all__ = [
    "ABORTED",
    "BUTTON_STAGE_LIMIT_S",
    "CAUGHT_OR_TAKEN",
    "DROPPED",
    "FAILURE",
    "HUMAN",
    "ROBOT",
    "S1",
    "S2",
    "S3",
    "SECONDARY_TASK",
    "SUCCESS",
    "TIMEOUT",
    "EpisodeEnd",
    "EpisodeListener",
    "EpisodeResult",
    "EpisodeStepper",
    "Rewards",
    "Step",
    "Transition",
    "label_liability",
    "label_strategy",
    "run_episode",
]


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
