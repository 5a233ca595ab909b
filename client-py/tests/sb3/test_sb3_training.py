"""SB3 trains on the env: PPO and SAC run a few thousand steps, HER works with the Dict env, and
a modest SAC run beats random actions on mean final pose error (a smoke test, not a result)."""

from __future__ import annotations

import os

import numpy as np
import torch
from stable_baselines3 import PPO, SAC, HerReplayBuffer

import wmr_gym
from wmr_gym.goal import GoalPoseRegulationEnv
from wmr_gym.sb3 import SB3VecEnv

torch.set_num_threads(1)
#: Short episodes near the goal so a few thousand steps are many episodes.
TASK = {"tau": 5.0, "control_period": 0.1, "start_half_width": 1.5, "include_reference": False,
        # a server of this module's own, so no other test's env lifecycle can touch it mid-training
        "server_name": f"pytest-sb3-{os.getpid()}"}
#: The learning smoke test runs on the default (shaped) reward with SB3's default entropy.
LEARN_TASK = TASK


def _final_error(policy: object, backend: str, episodes: int = 12) -> float:
    env = wmr_gym.PoseRegulationEnv(backend=backend, **LEARN_TASK)
    env.action_space.seed(0)  # the random baseline is reproducible too
    errs = []
    try:
        for ep in range(episodes):
            obs, _ = env.reset(seed=1000 + ep)
            done = False
            while not done:
                if policy is None:
                    action = env.action_space.sample()
                else:
                    action, _ = policy.predict(obs, deterministic=True)  # type: ignore[attr-defined]
                obs, _, term, trunc, info = env.step(action)
                done = term or trunc
            errs.append(info["metrics"]["final_centre_error_m"])
    finally:
        env.close()
    return float(np.mean(errs))


def test_ppo_trains_on_the_vecenv(backend: str) -> None:
    venv = SB3VecEnv(4, backend=backend, **TASK)
    try:
        PPO("MlpPolicy", venv, n_steps=256, batch_size=256, n_epochs=2, seed=0, device="cpu").learn(2048)
    finally:
        venv.close()


def test_sac_learns_better_than_random(backend: str) -> None:
    venv = SB3VecEnv(2, backend=backend, **LEARN_TASK)
    try:
        model = SAC("MlpPolicy", venv, learning_starts=500, seed=0, device="cpu",
                    policy_kwargs={"net_arch": [64, 64]})
        model.learn(5000)
    finally:
        venv.close()
    sac, rnd = _final_error(model, backend), _final_error(None, backend)
    assert sac < rnd, (sac, rnd)


def test_her_with_the_dict_env(backend: str) -> None:
    env = GoalPoseRegulationEnv(backend=backend, **{k: v for k, v in TASK.items() if k != "include_reference"})
    try:
        model = SAC("MultiInputPolicy", env, replay_buffer_class=HerReplayBuffer,
                    replay_buffer_kwargs={"n_sampled_goal": 4, "goal_selection_strategy": "future"},
                    learning_starts=200, seed=0, device="cpu")
        model.learn(600)
    finally:
        env.close()
