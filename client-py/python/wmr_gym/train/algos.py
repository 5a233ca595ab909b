"""Constructing the SB3 algorithm to train, with defaults suited to this task on a CPU.

Defaults (every one can be overridden with ``--hyper KEY=VALUE``): a 256x256 MLP, gamma 0.99
(episodes of 600 steps at 50 ms; the dense reward already pays for arriving early and staying),
SAC and TD3 with a replay buffer of 1M and 1000 random steps first, PPO with 8 x 256-step
rollouts per update.

SAC starts its automatically tuned entropy coefficient at 0.001 instead of SB3's 1.0: the
task's dense reward is a time average, about -(dt / tau) * 4 = -0.007 per step at 4 m and
50 ms, so with alpha = 1 the entropy bonus outweighs it a hundredfold and the policy stays
near-random until alpha has decayed (a first 100k-step run with alpha from 1.0 did worse than
standing still). The tuning still raises alpha when the entropy falls below its target.
"""

from __future__ import annotations

import ast
from typing import Any

import numpy as np

ALGOS = ("sac", "td3", "ppo")


def parse_hyper(items: list[str]) -> dict[str, Any]:
    """``KEY=VALUE`` strings to keyword arguments; values are Python literals, else strings."""
    out: dict[str, Any] = {}
    for item in items:
        key, sep, value = item.partition("=")
        if not sep or not key.isidentifier():
            raise ValueError(f"--hyper wants KEY=VALUE, got {item!r}")
        try:
            out[key] = ast.literal_eval(value)
        except (ValueError, SyntaxError):
            out[key] = value
    return out


def parse_config(items: list[str]) -> dict[str, Any]:
    """``KEY=JSON`` strings to task-config entries (validated by the server when the env opens)."""
    import json

    out: dict[str, Any] = {}
    for item in items:
        key, sep, value = item.partition("=")
        if not sep or not key.isidentifier():
            raise ValueError(f"--config wants KEY=JSON, got {item!r}")
        try:
            out[key] = json.loads(value)
        except json.JSONDecodeError as e:
            raise ValueError(f"--config {key}: not JSON ({e})") from e
    return out


def defaults(algo: str, num_envs: int) -> dict[str, Any]:
    """The default keyword arguments of `algo` for a vector env of `num_envs`."""
    common: dict[str, Any] = {"gamma": 0.99, "policy_kwargs": {"net_arch": [256, 256]}}
    if algo == "sac":
        return {**common, "learning_starts": 1000, "batch_size": 256, "buffer_size": 1_000_000, "ent_coef": "auto_0.001"}
    if algo == "td3":
        return {**common, "learning_starts": 1000, "batch_size": 256, "buffer_size": 1_000_000}
    if algo == "ppo":
        return {**common, "n_steps": max(16, 2048 // num_envs), "batch_size": 256, "n_epochs": 10}
    raise ValueError(f"unknown algorithm {algo!r} (known: {', '.join(ALGOS)})")


def make_model(algo: str, env: Any, *, seed: int, hyper: dict[str, Any]) -> Any:
    """The SB3 model of `algo` on `env` (CPU), defaults merged under `hyper`."""
    import stable_baselines3 as sb3
    from stable_baselines3.common.noise import NormalActionNoise

    kwargs = {**defaults(algo, env.num_envs), **hyper}
    if algo == "td3" and "action_noise" not in kwargs:
        kwargs["action_noise"] = NormalActionNoise(np.zeros(2), np.full(2, 0.1))
    cls = {"sac": sb3.SAC, "td3": sb3.TD3, "ppo": sb3.PPO}[algo]
    return cls("MlpPolicy", env, seed=seed, device="cpu", verbose=0, **kwargs)
