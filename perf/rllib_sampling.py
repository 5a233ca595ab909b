"""RLlib sampling throughput on wmr-gym: the native batch against RLlib's default vectorization.

    .venv-rllib/bin/python perf/rllib_sampling.py [--seconds 2] [--repeats 3] [--runners 1 2] [--envs 1 8 64]

For 1 and 2 env runners times 1, 8 and 64 envs each, it builds PPO (a 2 x 64 network, the
default config's sampling) and lets every env runner sample after a warm-up,
all at once (3 windows of 2 s per mode, the two modes alternating, the median), and prints
env-steps/s sampled (all env runners together) with

- ``native``: ``gym_env_vectorize_mode=VECTOR_ENTRY_POINT``, one
  :class:`~wmr_gym.vector.PoseRegulationVectorEnv` per env runner (one server round trip
  per batch);
- ``sync``: RLlib's default, Gymnasium's ``SyncVectorEnv`` over single envs (one round trip
  per env);

their ratio, measured in the same run, and where each env runner's time went: the env's
``step`` (vector env and RLlib's wrapper), the RLModule's forward pass, and the rest of the
sampling loop (RLlib's connectors and episode bookkeeping). A last table has the bare vector
envs stepped in a loop in this process (random actions, no RLlib), also inside Gymnasium's
``DictInfoToList`` as RLlib wraps them: the env's own floor, and what the wrapper costs.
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
from gymnasium.wrappers.vector import DictInfoToList
from ray.rllib.algorithms.ppo import PPOConfig
from ray.rllib.core.rl_module.default_model_config import DefaultModelConfig

import wmr_gym
import wmr_gym.rllib
from wmr_gym import _launcher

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


def build(runners: int, envs: int, mode: str) -> Any:
    """PPO whose `runners` env runners step `envs` envs each, vectorized as `mode` says."""
    # a server per mode: with SYNC every env is a client of its own, and a server takes 128
    server = f"{_launcher.default_name()}-bench-{mode}"
    config = (
        PPOConfig()
        .environment(wmr_gym.ENV_ID, env_config={**ENV_CONFIG, "server_name": server})
        .env_runners(
            num_env_runners=runners,
            num_envs_per_env_runner=envs,
            gym_env_vectorize_mode=MODES[mode],
            num_cpus_per_env_runner=0,
        )
        .rl_module(model_config=DefaultModelConfig(fcnet_hiddens=[64, 64]))
    )
    return config.build_algo()


def window(algo: Any, envs: int, seconds: float) -> dict[str, float]:
    """One timing window: every env runner samples for `seconds`, all at once; env-steps/s
    of them all, and the time shares summed over them."""
    chunk = max(envs * 16, 64)
    out = algo.env_runner_group.foreach_env_runner(
        lambda r: timed_sample(r, seconds, chunk), local_env_runner=False
    )
    total = sum(o["wall"] for o in out)
    return {
        "steps_per_s": sum(o["steps"] for o in out) / max(o["wall"] for o in out),
        "wall": total,
        "env": sum(o["env"] for o in out),
        "module": sum(o["module"] for o in out),
    }


def measure(runners: int, envs: int, seconds: float, repeats: int) -> dict[str, dict[str, float]]:
    """Both modes side by side: after a warm-up, `repeats` windows of each, alternating, so
    a load change on the machine hits both; the median env-steps/s and the time shares."""
    algos = {m: build(runners, envs, m) for m in MODES}
    try:
        for algo in algos.values():
            window(algo, envs, 1.0)
        runs: dict[str, list[dict[str, float]]] = {m: [] for m in MODES}
        for _ in range(repeats):
            for m, algo in algos.items():
                runs[m].append(window(algo, envs, seconds))
    finally:
        for algo in algos.values():
            algo.stop()
    out = {}
    for m, rs in runs.items():
        wall = sum(r["wall"] for r in rs)
        env_s, module_s = sum(r["env"] for r in rs), sum(r["module"] for r in rs)
        out[m] = {
            "steps_per_s": float(np.median([r["steps_per_s"] for r in rs])),
            "env": env_s / wall,
            "module": module_s / wall,
            "rest": 1.0 - (env_s + module_s) / wall,
        }
    return out


def bare(envs: int, mode: str, seconds: float, wrapped: bool) -> float:
    """Env-steps/s of the vector env alone in this process, random actions; `wrapped` in
    Gymnasium's ``DictInfoToList``, as RLlib's env runner wraps it."""
    if mode == "native":
        venv = wmr_gym.rllib.make_env({**ENV_CONFIG, "num_envs": envs})
    else:
        venv = gym.vector.SyncVectorEnv([lambda: wmr_gym.rllib.make_env(dict(ENV_CONFIG))] * envs)
    if wrapped:
        venv = DictInfoToList(venv)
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
    p.add_argument("--seconds", type=float, default=2.0, help="length of one timing window")
    p.add_argument("--repeats", type=int, default=3, help="timing windows per mode and row")
    p.add_argument("--runners", type=int, nargs="+", default=[1, 2])
    p.add_argument("--envs", type=int, nargs="+", default=[1, 8, 64])
    args = p.parse_args(argv)
    if args.seconds <= 0 or args.repeats < 1 or min(args.runners) < 1 or min(args.envs) < 1:
        p.error("--seconds, --repeats, --runners and --envs must be positive")

    os.environ.setdefault("RAY_USAGE_STATS_ENABLED", "0")
    ray.init(num_cpus=os.cpu_count(), include_dashboard=False, log_to_driver=False)
    wmr_gym.rllib.register()
    print(
        f"# RLlib {ray.__version__} sampling, gymnasium {gym.__version__}, {os.cpu_count()} cores "
        f"({platform.processor() or platform.machine()}), load {os.getloadavg()[0]:.2f}, "
        f"median of {args.repeats} windows of {args.seconds:g} s per mode, alternating"
    )
    print()
    print("| env runners | envs each | native steps/s | sync steps/s | native / sync "
          "| native: env / module / rest | sync: env / module / rest |")
    print("|---|---|---|---|---|---|---|")
    try:
        for runners in args.runners:
            for envs in args.envs:
                row = measure(runners, envs, args.seconds, args.repeats)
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
    print("| bare vector env, this process: envs | native | native, DictInfoToList "
          "| sync | sync, DictInfoToList | native / sync |")
    print("|---|---|---|---|---|---|")
    for envs in args.envs:
        r = {(m, w): bare(envs, m, args.seconds, w) for m in MODES for w in (False, True)}
        print(
            f"| {envs} | {r['native', False]:,.0f} | {r['native', True]:,.0f} "
            f"| {r['sync', False]:,.0f} | {r['sync', True]:,.0f} "
            f"| {r['native', False] / r['sync', False]:.2f}x |",
            flush=True,
        )

if __name__ == "__main__":
    main()
