"""The training VecEnv of a recipe, wrapped in SB3's ``VecMonitor``.

``WMR/PoseRegulation-v0`` trains on :class:`wmr_gym.sb3.SB3VecEnv` (one server round trip per
batch); the goal env ``WMR/PoseRegulationGoal-v0`` has Dict observations and a
``compute_reward`` that HER calls through ``env_method``, so it runs as N single envs in SB3's
``DummyVecEnv``. Either way ``VecMonitor`` writes the episode returns, lengths and the env's
``info["is_success"]`` to a Monitor CSV (``load_results`` of SB3 reads every
``*monitor.csv`` of a directory, so a resumed run writes a file of its own beside the first).
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

from ..registration import GOAL_ENV_ID

#: Keys of the env's step info that the Monitor CSV records per episode.
MONITOR_KEYWORDS = ("is_success",)


def make_vec_env(
    env_id: str, num_envs: int, config: dict[str, Any], *, seed: int, backend: str, server_name: str | None
) -> Any:
    """The unwrapped SB3 VecEnv of `env_id` with task `config`, seeded."""
    if env_id == GOAL_ENV_ID:
        import gymnasium as gym
        from stable_baselines3.common.vec_env import DummyVecEnv

        def make() -> Any:
            return gym.make(env_id, backend=backend, server_name=server_name, **config)

        env: Any = DummyVecEnv([make] * num_envs)
    else:
        from ..sb3 import SB3VecEnv

        env = SB3VecEnv(num_envs, backend=backend, server_name=server_name, **config)
    env.seed(seed)
    return env


def monitored(env: Any, filename: Path) -> Any:
    """`env` in a ``VecMonitor`` writing `filename` (must end in ``monitor.csv``)."""
    from stable_baselines3.common.vec_env import VecMonitor

    return VecMonitor(env, filename=str(filename), info_keywords=MONITOR_KEYWORDS)


def served_config(env: Any) -> dict[str, Any]:
    """The task config the server resolved for `env` (an unwrapped :func:`make_vec_env` result):
    every key, defaults included, so a record says exactly what the model was trained on."""
    if hasattr(env, "envs"):  # DummyVecEnv of goal envs
        return dict(env.envs[0].unwrapped.env.task_spec["config"])
    return dict(env.venv.task_spec["config"])  # SB3VecEnv over the native vector env
