"""Gymnasium's and SB3's env checkers pass on the plain and the Dict env, with no warning."""

from __future__ import annotations

import warnings

import gymnasium as gym
import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env as gym_check
from stable_baselines3.common.env_checker import check_env as sb3_check

import wmr_gym
import wmr_gym.goal


@pytest.mark.parametrize("env_id", ["WMR/PoseRegulation-v0", "WMR/PoseRegulationGoal-v0"])
def test_checkers(env_id: str, backend: str) -> None:
    env = gym.make(env_id, backend=backend)
    try:
        with warnings.catch_warnings():
            warnings.simplefilter("error")
            gym_check(env.unwrapped, skip_render_check=True)
            sb3_check(env.unwrapped, warn=True)
    finally:
        env.close()


def test_make_forms(backend: str) -> None:
    a = gym.make("wmr_gym:WMR/PoseRegulation-v0", backend=backend)
    b = gym.make("WMR/Paper-fig7-p3-v0", backend=backend)
    try:
        _, info = b.reset(seed=0)
        assert info["start"][:2] == [-4.5, -3.0]
        assert a.observation_space == a.unwrapped.observation_space
    finally:
        a.close()
        b.close()


def test_goal_env_reward_weights_come_from_the_served_config(backend: str) -> None:
    from wmr_gym.goal import GoalPoseRegulationEnv

    env = GoalPoseRegulationEnv(backend=backend, tau=4.0, control_period=0.1,
                                reward={"position": 2.0, "heading": 0.5})
    try:
        assert env.env.task_spec["config"]["reward"]["effort"] == 0.05  # resolved default
        achieved = np.array([3.0, 4.0, 0.0, 1.0], dtype=np.float32)  # 5 m off, 90 deg off
        r = env.compute_reward(achieved, wmr_gym.goal.ORIGIN, {})
        assert r == pytest.approx(-(0.1 / 4.0) * (2.0 * 5.0 + 0.5 * 1.0))
    finally:
        env.close()
