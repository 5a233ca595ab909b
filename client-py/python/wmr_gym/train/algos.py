"""Constructing the algorithm to train from a recipe's ``hyper`` keyword arguments.

Two families share SB3's API and zip format: Stable-Baselines3 itself (``sac``, ``td3``,
``ppo``, on torch) and SBX (``sbx-sac``, ``sbx-tqc``, ``sbx-crossq``: the JAX versions, whose
jitted updates cost less per gradient step on a CPU; the ``sbx`` extra installs them). The values
themselves live in the recipes (``recipes/*.yml``); this module only turns them into a model, as
RL Zoo does: ``policy`` is the first argument (default ``MlpPolicy``),
``replay_buffer_class`` is given by name (``HerReplayBuffer``), ``noise_type``/``noise_std``
build the action noise of TD3, and ``lin_<v>`` (``learning_rate``, ``clip_range``) is RL Zoo's
linear schedule from ``v`` down to 0 over the run's timesteps. Our own defaults (``seed``,
``device="cpu"``, ``verbose=0``) sit under the recipe and ``--hyper``, so any of them can be
overridden.
"""

from __future__ import annotations

import ast
import copy
import json
import os
from typing import Any

import numpy as np

from .._sbx import import_sbx

#: SB3's algorithms, by the name a recipe's ``algo`` gives them.
SB3_ALGOS = ("sac", "td3", "ppo")
#: SBX's, prefixed ``sbx-``; the class names of the ``sbx`` package.
SBX_ALGOS = {"sbx-sac": "SAC", "sbx-tqc": "TQC", "sbx-crossq": "CrossQ"}
ALGOS = (*SB3_ALGOS, *SBX_ALGOS)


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


def algo_class(algo: str) -> Any:
    """The SB3 or SBX class of `algo`; ``ValueError`` for an unknown name or a missing ``sbx``."""
    if algo in SBX_ALGOS:
        return getattr(import_sbx(f"algorithm {algo}"), SBX_ALGOS[algo])
    import stable_baselines3 as sb3

    classes = {"sac": sb3.SAC, "td3": sb3.TD3, "ppo": sb3.PPO}
    if algo not in classes:
        raise ValueError(f"unknown algorithm {algo!r} (known: {', '.join(ALGOS)})")
    return classes[algo]


def single_threaded_xla() -> None:
    """Makes XLA (SBX's JAX backend) run on one CPU thread, as torch does with ``--threads 1``;
    effective only before JAX is first imported."""
    flags = os.environ.get("XLA_FLAGS", "")
    if "intra_op_parallelism_threads" not in flags:
        os.environ["XLA_FLAGS"] = f"{flags} --xla_cpu_multi_thread_eigen=false intra_op_parallelism_threads=1".strip()


def _replay_buffer_class(name: Any) -> Any:
    if not isinstance(name, str):
        return name
    from stable_baselines3.common import buffers
    import stable_baselines3 as sb3

    for module in (sb3, buffers):
        if hasattr(module, name):
            return getattr(module, name)
    raise ValueError(f"replay_buffer_class {name!r}: not a class of stable_baselines3 (e.g. HerReplayBuffer)")


#: Keyword arguments that may be RL Zoo's linear schedules, ``lin_<initial value>``.
SCHEDULED = ("learning_rate", "clip_range")


class LinearSchedule:
    """RL Zoo's ``lin_<v>``: `v` times SB3's progress remaining (1 at the start, 0 at the end);
    a class, not a closure, so a saved model loads without this module's source."""

    def __init__(self, initial: float) -> None:
        self.initial = initial

    def __call__(self, progress_remaining: float) -> float:
        return progress_remaining * self.initial


def _schedule(key: str, value: Any) -> Any:
    if not (isinstance(value, str) and value.startswith("lin_")):
        return value
    try:
        return LinearSchedule(float(value.removeprefix("lin_")))
    except ValueError:
        raise ValueError(f"{key} {value!r}: a linear schedule is lin_<number>, e.g. lin_0.0003") from None


def model_kwargs(hyper: dict[str, Any], num_actions: int = 2) -> tuple[str, dict[str, Any]]:
    """The policy name and the keyword arguments of the SB3 constructor for `hyper`."""
    from stable_baselines3.common.noise import NormalActionNoise, OrnsteinUhlenbeckActionNoise

    kw = copy.deepcopy(hyper)  # SB3 adds keys to policy_kwargs in place; the record keeps ours
    policy = str(kw.pop("policy", "MlpPolicy"))
    for key in SCHEDULED:
        if key in kw:
            kw[key] = _schedule(key, kw[key])
    if "replay_buffer_class" in kw:
        kw["replay_buffer_class"] = _replay_buffer_class(kw["replay_buffer_class"])
    noise_type, noise_std = kw.pop("noise_type", None), float(kw.pop("noise_std", 0.1))
    if noise_type is not None:
        mean, std = np.zeros(num_actions), np.full(num_actions, noise_std)
        noises = {"normal": NormalActionNoise, "ornstein-uhlenbeck": OrnsteinUhlenbeckActionNoise}
        if noise_type not in noises:
            raise ValueError(f"noise_type {noise_type!r}: known are {', '.join(noises)}")
        kw["action_noise"] = noises[noise_type](mean, std)
    return policy, kw


def make_model(algo: str, env: Any, *, seed: int, hyper: dict[str, Any]) -> Any:
    """The SB3 model of `algo` on `env`; `hyper` overrides every default, verbose and device too."""
    policy, kw = model_kwargs(hyper, int(np.prod(env.action_space.shape)))
    kwargs = {"seed": seed, "device": "cpu", "verbose": 0, **kw}
    return algo_class(algo)(policy, env, **kwargs)


def load_model(algo: str, path: str, env: Any, *, hyper: dict[str, Any]) -> Any:
    """A saved model of `algo` to continue training on `env` (``--resume``).

    Only the keys that may change between runs are passed on (device, verbose, tensorboard
    log); the rest was saved with the model.
    """
    keep = {k: hyper[k] for k in ("device", "verbose", "tensorboard_log") if k in hyper}
    return algo_class(algo).load(path, env=env, **{"device": "cpu", "verbose": 0, **keep})
