"""Gymnasium's and SB3's env checkers pass on every registered id, with no warning."""

from __future__ import annotations

import warnings

import gymnasium as gym
import pytest
from gymnasium.utils.env_checker import check_env as gym_check
from stable_baselines3.common.env_checker import check_env as sb3_check

import wmr_gym  # noqa: F401  (registers the ids)
from wmr_gym.registration import all_ids


@pytest.mark.parametrize("env_id", all_ids())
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
