"""``include_body_goal``: the goal seen from the robot, served as three named entries."""

from __future__ import annotations

import warnings

import gymnasium as gym
import numpy as np
from gymnasium.utils.env_checker import check_env

import wmr_gym  # noqa: F401  (registers the ids)


def test_the_body_frame_goal_is_served_named_and_follows_the_pose(backend: str) -> None:
    plain = gym.make("WMR/PoseRegulation-v0", backend=backend)
    env = gym.make("WMR/PoseRegulation-v0", backend=backend, include_body_goal=True)
    try:
        n = plain.observation_space.shape[0]
        assert env.observation_space.shape == (n + 3,)
        names = [e["name"] for e in env.unwrapped.spec_table][n:]
        assert names == ["goal_x_body", "goal_y_body", "goal_distance"]
        # goal 2 m ahead of a robot at (1, 0) facing +y
        obs, _ = env.reset(seed=0, options={"start": [1, 0, 90], "goal": [1, 2, 90], "disturbance": [0, 0]})
        np.testing.assert_allclose(obs[n:], [2.0, 0.0, 2.0], atol=1e-5)
        plain_obs, _ = plain.reset(seed=4)
        obs, _ = env.reset(seed=4)
        rng = np.random.default_rng(0)
        for _ in range(30):
            a = rng.uniform(-1, 1, 2).astype(np.float32)
            plain_obs, *_ = plain.step(a)
            obs, *_ = env.step(a)
        np.testing.assert_array_equal(obs[:n], plain_obs)
        x, y, c, s = (float(v) for v in obs[:4])
        np.testing.assert_allclose(obs[n:], [-(c * x + s * y), s * x - c * y, np.hypot(x, y)], atol=1e-5)
        with warnings.catch_warnings():
            warnings.simplefilter("error")
            check_env(env.unwrapped, skip_render_check=True)
    finally:
        env.close()
        plain.close()
