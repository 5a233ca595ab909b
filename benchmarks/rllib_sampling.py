"""RLlib sampling throughput on wmr-gym: the native batch against RLlib's default vectorization.

    .venv-rllib/bin/python benchmarks/rllib_sampling.py [--seconds 4] [--runners 1 2] [--envs 1 8 64]

For 1 and 2 env runners times 1, 8 and 64 envs each, it builds PPO (a 2 x 64 network, the
default config's sampling), lets every env runner sample for `--seconds` after a warm-up,
all at once, and prints env-steps/s sampled (all env runners together) with

- ``native``: ``gym_env_vectorize_mode=VECTOR_ENTRY_POINT``, one
  :class:`~wmr_gym.vector.PoseRegulationVectorEnv` per env runner (one server round trip
  per batch);
- ``sync``: RLlib's default, Gymnasium's ``SyncVectorEnv`` over single envs (one round trip
  per env);

their ratio, measured in the same run, and where each env runner's time went: the env's
``step`` (vector env and RLlib's wrapper), the RLModule's forward pass, and the rest of the
sampling loop (RLlib's connectors and episode bookkeeping). A last table has the bare vector
envs stepped in a loop in this process (random actions, no RLlib): the env's own floor.
Needs the ``rllib`` extra (``scripts/venv-rllib.sh``). The figures are in ``docs/scale.md``.
"""

from __future__ import annotations

import argparse
import os
import platform
import sys
import time
from typing import Any

import gymnasium as gym
import numpy as np
import ray
import ray.cloudpickle
from ray.rllib.algorithms.ppo import PPOConfig
from ray.rllib.core.rl_module.default_model_config import DefaultModelConfig

import wmr_gym
import wmr_gym.rllib

ray.cloudpickle.register_pickle_by_value(sys.modules[__name__])

MODES = {"native": gym.VectorizeMode.VECTOR_ENTRY_POINT, "sync": gym.VectorizeMode.SYNC}
#: The task as the shipped recipes train it.
ENV_CONFIG = {"control_period": 0.05}


def timed_sample(env_runner: Any, seconds: float, chunk: int) -> dict[str, float]:
    """Runs in an env runner: samples `chunk` env steps at a time for `seconds`, timing the
    env's step and the module's forward pass by wrapping them."""
    spent = {"env": 0.0, "module": 0.0}

    def timed(fn: Any, key: str) -> Any:
        def call(*a: Any, **k: Any) -> Any:
            t = time.perf_counter()
            try:
                return fn(*a, **k)
            finally:
                spent[key] += time.perf_counter() - t

        return call

    env, module = env_runner.env, env_runner.module
    env.step = timed(env.step, "env")
    module.forward_exploration = timed(module.forward_exploration, "module")
    steps = 0
    t0 = time.perf_counter()
    try:
        while time.perf_counter() - t0 < seconds:
            episodes = env_runner.sample(num_timesteps=chunk)
            steps += sum(e.env_steps() for e in episodes)
    finally:
        del env.step, module.forward_exploration
    return {"steps": steps, "wall": time.perf_counter() - t0, **spent}


def measure(runners: int, envs: int, mode: str, seconds: float) -> dict[str, float]:
    """Env-steps/s sampled by `runners` env runners of `envs` envs each, and the shares."""
    config = (
        PPOConfig()
        .environment(wmr_gym.ENV_ID, env_config=dict(ENV_CONFIG))
        .env_runners(
            num_env_runners=runners,
            num_envs_per_env_runner=envs,
            gym_env_vectorize_mode=MODES[mode],
            num_cpus_per_env_runner=0,
        )
        .rl_module(model_config=DefaultModelConfig(fcnet_hiddens=[64, 64]))
    )
    algo = config.build_algo()
    try:
        group = algo.env_runner_group
        chunk = max(envs * 16, 64)
        group.foreach_env_runner(lambda r: timed_sample(r, 1.0, chunk), local_env_runner=False)
        out = group.foreach_env_runner(
            lambda r: timed_sample(r, seconds, chunk), local_env_runner=False
        )
    finally:
        algo.stop()
    wall = max(o["wall"] for o in out)
    total = sum(o["wall"] for o in out)
    env_s, module_s = sum(o["env"] for o in out), sum(o["module"] for o in out)
    return {
        "steps_per_s": sum(o["steps"] for o in out) / wall,
        "env": env_s / total,
        "module": module_s / total,
        "rest": 1.0 - (env_s + module_s) / total,
    }


def bare(envs: int, mode: str, seconds: float) -> float:
    """Env-steps/s of the vector env alone in this process, random actions."""
    if mode == "native":
        venv = wmr_gym.rllib.make_env({**ENV_CONFIG, "num_envs": envs})
    else:
        venv = gym.vector.SyncVectorEnv([lambda: wmr_gym.rllib.make_env(dict(ENV_CONFIG))] * envs)
    try:
        venv.reset(seed=0)
        rng = np.random.default_rng(0)
        actions = rng.uniform(-1, 1, (256, envs, 2)).astype(np.float32)
        steps, t0 = 0, time.perf_counter()
        while time.perf_counter() - t0 < seconds:
            venv.step(actions[steps % 256])
            steps += 1
        return steps * envs / (time.perf_counter() - t0)
    finally:
        venv.close()


def main(argv: list[str] | None = None) -> None:
    """Prints the tables (markdown)."""
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--seconds", type=float, default=4.0, help="sampling time per row")
    p.add_argument("--runners", type=int, nargs="+", default=[1, 2])
    p.add_argument("--envs", type=int, nargs="+", default=[1, 8, 64])
    args = p.parse_args(argv)
    if args.seconds <= 0 or min(args.runners) < 1 or min(args.envs) < 1:
        p.error("--seconds, --runners and --envs must be positive")

    os.environ.setdefault("RAY_USAGE_STATS_ENABLED", "0")
    ray.init(num_cpus=os.cpu_count(), include_dashboard=False, log_to_driver=False)
    wmr_gym.rllib.register()
    print(
        f"# RLlib {ray.__version__} sampling, gymnasium {gym.__version__}, {os.cpu_count()} cores "
        f"({platform.processor() or platform.machine()}), load {os.getloadavg()[0]:.2f}, "
        f"{args.seconds:g} s per row"
    )
    print()
    print("| env runners | envs each | native steps/s | sync steps/s | native / sync "
          "| native: env / module / rest | sync: env / module / rest |")
    print("|---|---|---|---|---|---|---|")
    try:
        for runners in args.runners:
            for envs in args.envs:
                row = {m: measure(runners, envs, m, args.seconds) for m in MODES}
                shares = {
                    m: " / ".join(f"{100 * row[m][k]:.0f} %" for k in ("env", "module", "rest"))
                    for m in MODES
                }
                print(
                    f"| {runners} | {envs} | {row['native']['steps_per_s']:,.0f} "
                    f"| {row['sync']['steps_per_s']:,.0f} "
                    f"| {row['native']['steps_per_s'] / row['sync']['steps_per_s']:.2f}x "
                    f"| {shares['native']} | {shares['sync']} |",
                    flush=True,
                )
    finally:
        ray.shutdown()
    print()
    print("| bare vector env, this process | envs | native steps/s | sync steps/s | native / sync |")
    print("|---|---|---|---|---|")
    for envs in args.envs:
        n, s = bare(envs, "native", args.seconds / 2), bare(envs, "sync", args.seconds / 2)
        print(f"| | {envs} | {n:,.0f} | {s:,.0f} | {n / s:.2f}x |", flush=True)


if __name__ == "__main__":
    main()
