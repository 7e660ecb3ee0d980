"""The Gymnasium environment colearn/Handover-v0: the API contract and the method's rewards."""

from __future__ import annotations

import gymnasium
import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env

import colearn_cli.sweeps.gym  # noqa: F401  (registers colearn/Handover-v0)
from colearn_cli.sweeps.gym import ENV_ID, HandoverEnv


def test_the_environment_passes_gymnasiums_env_checker():
    env = gymnasium.make(ENV_ID, profile="trainer", render_mode="ansi")
    check_env(env.unwrapped)
    assert env.unwrapped.render().startswith("phase=")
    env.close()


def rollout(env: HandoverEnv, seed: int, episodes: int, policy) -> list[tuple]:
    out = []
    obs, info = env.reset(seed=seed)
    for _ in range(episodes):
        done = False
        while not done:
            obs, reward, done, truncated, info = env.step(policy(obs, info))
            assert not truncated
        out.append((info["outcome"], info["strategy"], info["liability"], round(info["score"], 9)))
        obs, info = env.reset()
    return out


def first_valid(obs, info) -> int:
    return int(np.flatnonzero(info["action_mask"])[-1])  # go_to_human, serve, open_full


def test_a_seeded_rollout_is_deterministic_and_scores_like_the_method():
    a = rollout(HandoverEnv(profile="puller"), 7, 5, first_valid)
    b = rollout(HandoverEnv(profile="puller"), 7, 5, first_valid)
    assert a == b
    for outcome, strategy, liability, score in a:
        assert outcome in ("success", "failure")
        assert (
            (10 <= score <= 30 and strategy in ("S1", "S2", "S3"))
            if outcome == "success"
            else (score == -10 and liability)
        )


def test_the_final_reward_is_the_step_penalty_plus_the_shared_score():
    env = HandoverEnv(profile="trainer")
    env.reset(seed=3)
    rewards, info, done = [], {}, False
    while not done:
        _, r, done, _, info = env.step(first_valid(None, env._info()))
        rewards.append(r)
    assert all(r == -1 for r in rewards[:-1])
    expected = -1 + (10 + info["seconds_left"] if info["outcome"] == "success" else -10)
    assert rewards[-1] == pytest.approx(expected)


def test_an_invalid_action_index_is_taken_modulo_the_phase_actions():
    env = HandoverEnv(profile="trainer")
    obs, info = env.reset(seed=1)
    assert info["phase"] == "start" and list(info["action_mask"]) == [1, 1, 0]
    obs, _, _, _, info = env.step(3)  # 3 mod 2 = 1: go_to_human
    assert (
        info["invalid_action"] and info["action"] == "go_to_human" and info["phase"] == "approach"
    )


def test_the_pybullet_world_passes_the_env_checker_too():
    pytest.importorskip("pybullet")
    pytest.importorskip("colearn_cli.worlds.pybullet")
    env = HandoverEnv(profile="puller", world="pybullet")
    check_env(env, skip_render_check=True)
    env.close()
