"""The env creator RLlib's env runners build wmr-gym envs with, and its registration."""

from __future__ import annotations

from typing import Any, Mapping

import gymnasium as gym
from gymnasium.vector import AutoresetMode

from ..env import PoseRegulationEnv
from ..registration import ENV_ID
from ..vector import PoseRegulationVectorEnv


def make_env(config: Mapping[str, Any] | None = None) -> gym.Env | gym.vector.VectorEnv:
    """RLlib env creator: one env, or the native vector env when `config` has ``num_envs``.

    `config` is RLlib's ``env_config`` (an ``EnvContext``): the keyword arguments of
    :class:`~wmr_gym.env.PoseRegulationEnv` (task config keys such as ``control_period``,
    ``reset_options``, ``server_name``...). RLlib adds ``num_envs`` when it builds the env
    runner's envs through the vector entry point; the vector env then autoresets on the next
    step (``NEXT_STEP``), as RLlib expects.
    """
    kwargs = dict(config or {})
    num_envs = kwargs.pop("num_envs", None)
    if "autoreset_mode" in kwargs:
        raise ValueError(
            "env_config must not set 'autoreset_mode': RLlib's env runners need NEXT_STEP, "
            "which wmr_gym.rllib.make_env sets"
        )
    if num_envs is None:
        return PoseRegulationEnv(**kwargs)
    return PoseRegulationVectorEnv(num_envs, autoreset_mode=AutoresetMode.NEXT_STEP, **kwargs)


def register(name: str = ENV_ID) -> None:
    """Registers :func:`make_env` with Ray under `name` (default ``WMR/PoseRegulation-v0``),
    so ``PPOConfig().environment(name, env_config=...)`` builds wmr-gym envs on every env
    runner of the cluster. Call it in the driver before building the algorithm."""
    from ray.tune.registry import register_env

    register_env(name, make_env)
