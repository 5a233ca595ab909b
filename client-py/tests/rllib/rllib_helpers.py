"""Helpers of the Ray RLlib tests: a small PPO config on wmr-gym, where env runners run.

Kept small for a shared 2-core machine: 10-step episodes, a 16-unit network, 160 env steps
per iteration. Functions of this module reach Ray workers by value (registered with Ray's
cloudpickle below), so workers need not import the tests.
"""

from __future__ import annotations

import sys
from typing import Any, Callable

import gymnasium as gym
import ray.cloudpickle
from ray.rllib.algorithms.ppo import PPOConfig
from ray.rllib.core.rl_module.default_model_config import DefaultModelConfig

import wmr_gym
import wmr_gym.rllib

ray.cloudpickle.register_pickle_by_value(sys.modules[__name__])

#: 10-step episodes.
SHORT = {"tau": 1.0, "control_period": 0.1}
#: Env steps per training iteration with 2 env runners: 4 envs x 20 steps (2 episodes) each.
TRAIN_BATCH = 160


def ppo_config(
    *,
    num_env_runners: int = 2,
    num_envs: int = 4,
    native: bool = True,
    env: Any = wmr_gym.ENV_ID,
    **callbacks: Callable[..., Any],
) -> PPOConfig:
    """A tiny PPO config on 10-step episodes; `native` picks the vector entry point (one
    server round trip per batch) over RLlib's default SYNC vectorization."""
    mode = gym.VectorizeMode.VECTOR_ENTRY_POINT if native else gym.VectorizeMode.SYNC
    batch = TRAIN_BATCH * max(num_env_runners, 1) // 2
    return (
        PPOConfig()
        .environment(env, env_config=dict(SHORT))
        .env_runners(
            num_env_runners=num_env_runners,
            num_envs_per_env_runner=num_envs,
            gym_env_vectorize_mode=mode,
            rollout_fragment_length=batch // (max(num_env_runners, 1) * num_envs),
            sample_timeout_s=120.0,
        )
        .training(train_batch_size_per_learner=batch, minibatch_size=80, num_epochs=1)
        .rl_module(model_config=DefaultModelConfig(fcnet_hiddens=[16]))
        .fault_tolerance(
            restart_failed_env_runners=True,
            delay_between_env_runner_restarts_s=1.0,
        )
        .callbacks(**callbacks)
        .debugging(seed=0)
    )


def runners(algo: Any) -> list[dict[str, Any]]:
    """:func:`wmr_gym.rllib.describe_env_runner` of each healthy remote env runner."""
    return algo.env_runner_group.foreach_env_runner(
        wmr_gym.rllib.describe_env_runner, local_env_runner=False
    )


def alive(pid: int) -> bool:
    """Whether process `pid` runs (not a zombie)."""
    try:
        with open(f"/proc/{pid}/stat") as f:
            return f.read().rsplit(")", 1)[1].split()[0] not in ("Z", "X")
    except FileNotFoundError:
        return False
