"""Hyperparameter samplers of ``wmr-train --optimize``: RL Zoo's ranges, trimmed to what trains
on a CPU in minutes.

Each sampler draws from an optuna trial and returns SB3 keyword arguments that update a
recipe's ``hyper`` (``policy_kwargs`` is merged key by key, so a recipe's own entries the
sampler does not draw stay).
"""

from __future__ import annotations

import copy
from typing import Any

#: Network widths by name (a categorical optuna parameter must be a plain value).
NET_ARCH = {"small": [64, 64], "medium": [128, 128], "big": [256, 256]}


def sample_ppo(trial: Any, num_envs: int) -> dict[str, Any]:
    """PPO: rollout length, minibatch, epochs, discount, GAE, clipping, learning rate, entropy,
    gradient clipping, initial action std and widths."""
    n_steps = trial.suggest_categorical("n_steps", [128, 256, 512, 1024])
    batch_size = trial.suggest_categorical("batch_size", [64, 128, 256, 512])
    net = NET_ARCH[trial.suggest_categorical("net_arch", ["small", "medium", "big"])]
    return {
        "n_steps": n_steps,
        "batch_size": min(batch_size, n_steps * num_envs),  # a minibatch within one rollout
        "n_epochs": trial.suggest_categorical("n_epochs", [5, 10, 20]),
        "gamma": trial.suggest_categorical("gamma", [0.98, 0.99, 0.995, 0.999]),
        "gae_lambda": trial.suggest_categorical("gae_lambda", [0.9, 0.95, 0.98, 1.0]),
        "clip_range": trial.suggest_categorical("clip_range", [0.1, 0.2, 0.3]),
        "learning_rate": trial.suggest_float("learning_rate", 3e-5, 3e-3, log=True),
        "ent_coef": trial.suggest_float("ent_coef", 1e-8, 1e-2, log=True),
        "max_grad_norm": trial.suggest_categorical("max_grad_norm", [0.3, 0.5, 1.0, 2.0]),
        "policy_kwargs": {
            "log_std_init": trial.suggest_float("log_std_init", -3.0, 0.0),
            "net_arch": {"pi": net, "vf": net},
        },
    }


def sample_off_policy(trial: Any, algo: str) -> dict[str, Any]:
    """SAC, TD3, TQC and CrossQ: discount, learning rate, batch, updates per step, soft-update
    rate (not CrossQ, which has no target networks), warm-up and widths."""
    train_freq = trial.suggest_categorical("train_freq", [1, 2, 4])
    net = NET_ARCH[trial.suggest_categorical("net_arch", ["small", "medium", "big"])]
    out: dict[str, Any] = {
        "gamma": trial.suggest_categorical("gamma", [0.95, 0.98, 0.99, 0.995]),
        "learning_rate": trial.suggest_float("learning_rate", 1e-4, 3e-3, log=True),
        "batch_size": trial.suggest_categorical("batch_size", [128, 256, 512]),
        "train_freq": train_freq,
        "gradient_steps": train_freq,
        "learning_starts": trial.suggest_categorical("learning_starts", [500, 2000, 5000]),
        "policy_kwargs": {"net_arch": {"pi": net, "qf": net} if algo == "sbx-crossq" else net},
    }
    if algo != "sbx-crossq":
        out["tau"] = trial.suggest_categorical("tau", [0.005, 0.01, 0.02, 0.05])
    return out


def sample(trial: Any, algo: str, num_envs: int) -> dict[str, Any]:
    """The sampled keyword arguments of `algo`."""
    return sample_ppo(trial, num_envs) if algo == "ppo" else sample_off_policy(trial, algo)


def merged(hyper: dict[str, Any], sampled: dict[str, Any]) -> dict[str, Any]:
    """`hyper` updated by `sampled`, ``policy_kwargs`` key by key."""
    out = copy.deepcopy(hyper)
    for key, value in sampled.items():
        if key == "policy_kwargs":
            out["policy_kwargs"] = {**out.get("policy_kwargs", {}), **value}
        else:
            out[key] = value
    return out
