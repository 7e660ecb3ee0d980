"""Episodes on the event-level world with scripted humans: outcome, strategy, liability, rewards."""

from __future__ import annotations

import numpy as np
import pytest

from colearn_cli.core.episode import run_episode
from colearn_cli.core.humans import HumanModel, Intent
from colearn_cli.core.protocol import load_protocol
from colearn_cli.core.signals import DetectRules
from colearn_cli.worlds.events import EventWorld
from tests.worlds.scripted import Absent, Catcher, LateEntry, Puller, ScriptedRobot, Taker, policy

P = load_protocol("thesis")
RULES = DetectRules.from_protocol(P)


def play(human: HumanModel, pol, seed: int = 0, protocol=P, abort=None):
    world = EventWorld(
        protocol, human, np.random.default_rng(seed), np.random.default_rng(seed + 1)
    )
    robot = ScriptedRobot(pol)
    return run_episode(world, robot, protocol, RULES, abort=abort), robot, world


def test_robot_lets_go_over_a_palm_up_hand_is_strategy_s1():
    res, robot, _ = play(Catcher(), policy(transfer="open_full"))
    assert res.outcome == "success" and res.strategy == "S1" and res.liability is None
    assert [s.action for s in res.steps][-1] == "open_full"
    assert res.score == pytest.approx(10 + res.seconds_left)
    # the terminal reward goes to the step in progress, with its step penalty
    assert res.steps[-1].reward == pytest.approx(-1 + 10 + res.seconds_left)
    assert all(s.reward == -1 for s in res.steps[:-1])


def test_success_after_pull_is_strategy_s2():
    res, robot, _ = play(
        Puller(),
        policy(approach="serve", transfer="wait", transfer_after={"pulled_closed": "open_full"}),
    )
    assert res.outcome == "success" and res.strategy == "S2"
    assert res.steps[-1].state == "pulled_closed" and res.steps[-1].action == "open_full"


def test_taking_from_a_half_open_hand_is_strategy_s3():
    res, robot, _ = play(
        Taker(),
        policy(approach="serve", transfer="open_partial", transfer_after={"partly_open": "wait"}),
    )
    assert res.outcome == "success" and res.strategy == "S3"
    assert "open_full" not in [s.action for s in res.steps]


def test_opening_fully_with_no_hand_under_the_object_drops_it_robot_liable():
    res, _, _ = play(Absent(), policy(transfer="open_full"))
    assert res.outcome == "failure" and res.end_cause == "dropped" and res.liability == "robot"
    assert res.score == -10
    assert res.steps[-1].reward == pytest.approx(-1 - 10)


def test_hand_that_never_enters_times_out_human_liable():
    res, _, _ = play(Absent(), policy(start="wait"))
    assert res.outcome == "failure" and res.end_cause == "timeout" and res.liability == "human"
    assert res.seconds_left == 0 and res.duration_s == pytest.approx(P.episode_seconds)
    # every wait lasted the decision timeout: nothing changed
    assert len(res.steps) == pytest.approx(P.episode_seconds / P.decision_timeout_s, abs=1)


def test_clock_running_out_while_the_human_signals_is_the_robots_fault():
    res, _, _ = play(Catcher(), policy(start="wait"))
    assert res.end_cause == "timeout" and res.liability == "robot"


def test_a_wait_ends_when_the_observation_changes():
    res, robot, _ = play(LateEntry(delay=1.0), policy(start="wait"))
    first = res.steps[0]
    assert first.state == "initial" and first.action == "wait"
    assert first.next_state == "in_ws"
    # the wait ended when the hand arrived (1 s + ~0.6 s to enter), before the 2 s timeout
    assert 1.0 < first.t_end < P.decision_timeout_s - 0.1
    assert any(s.state == "in_ws" for s in res.steps)


class Distracted(Catcher):
    """Loses the asteroid at 0.5 s for good."""

    def act(self, perception, t):
        if perception.task_stage != "running":
            return super().act(perception, t)
        lost = t >= 0.5
        return Intent(
            hand_in_ws=True,
            palm_up=True,
            tracking=not lost,
            hold_button=False,
            reconsider_after=None if lost else 0.5 - t,
        )


def test_losing_the_asteroid_past_the_grace_period_fails_human_liable():
    res, _, _ = play(Distracted(), policy(start="wait"))
    assert res.end_cause == "secondary_task" and res.liability == "human"
    assert res.duration_s == pytest.approx(0.5 + P.track_grace_seconds, abs=0.01)


def test_an_aborted_episode_is_not_learned_from():
    calls = {"n": 0}

    def abort():
        calls["n"] += 1
        return "operator" if calls["n"] > 3 else None

    world = EventWorld(P, Catcher(), np.random.default_rng(0), np.random.default_rng(1))
    robot = ScriptedRobot(policy())
    robot.q[:] = 1.5
    eps = robot.epsilon
    res = run_episode(world, robot, P, RULES, abort=abort)
    assert res.outcome == "aborted" and res.end_cause == "aborted: operator"
    assert res.score is None and res.liability is None and res.strategy is None
    assert np.all(robot.q == 1.5) and robot.epsilon == eps


def test_the_human_sees_the_score_the_robot_learns_from():
    human = Catcher()
    res, _, _ = play(human, policy())
    assert human.scores == [res.score]
    assert res.robot_reward == res.score


def test_binary_reward_variant_drops_the_time_bonus_for_the_robot_only():
    proto = P.with_overrides({"reward": "binary"})
    human = Catcher()
    world = EventWorld(proto, human, np.random.default_rng(0), np.random.default_rng(1))
    res = run_episode(world, ScriptedRobot(policy()), proto, RULES)
    assert res.robot_reward == 10 and res.score == pytest.approx(10 + res.seconds_left)


def test_a_world_that_fails_at_reset_aborts_the_episode_with_its_cause():
    from colearn_cli.core.world import WorldError

    class Broken(EventWorld):
        def reset(self):
            raise WorldError("watchdog: tracking quiet for 300 ms")

    world = Broken(P, Catcher(), np.random.default_rng(0), np.random.default_rng(1))
    robot = ScriptedRobot(policy())
    res = run_episode(world, robot, P, RULES)
    assert (
        res.outcome == "aborted" and res.end_cause == "aborted: watchdog: tracking quiet for 300 ms"
    )
    assert res.steps == ()
