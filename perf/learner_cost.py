"""What an off-policy learner's env step costs, SB3 (torch) against SBX (JAX), in one run.

    python perf/learner_cost.py [--steps 3000] [--learners sb3-sac,sbx-sac,...] [--json FILE]

Each learner trains on ``SB3VecEnv(4)`` at the recipes' settings (batch 256, one gradient step
per vector step, buffer warm before timing) in a subprocess of its own (so torch's and XLA's
thread settings and JIT caches do not mix), for ``--steps`` env steps after a warm-up that
fills ``learning_starts`` and compiles the JAX update. The wall time is split into:

- ``env``: inside the VecEnv (``step_async``/``step_wait``/``reset``: the server's step and the
  shared-memory round trip); the env rows below split that into the in-process step
  (``backend="local"``) and the IPC round trip (the rest);
- ``update``: inside the algorithm's ``train`` (sampling the replay buffer, gradient steps);
- ``rest``: everything else of SB3's loop (the policy's action sampling, the replay-buffer
  writes, callbacks).

Torch runs on one thread; XLA on one too (``--xla-threads 0`` leaves it its own choice), since
on 2 cores the server needs the other. Prints a table with each learner's env-steps/s and its
ratio to ``sb3-sac``, and the CPU model and load averages it was measured under.
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import time
from typing import Any

#: Learner name -> (algo of wmr_gym.train.algos, SB3/SBX keyword arguments).
LEARNERS: dict[str, tuple[str, dict[str, Any]]] = {
    "sb3-sac": ("sac", {"policy_kwargs": {"net_arch": [128, 128]}}),
    "sbx-sac": ("sbx-sac", {"policy_kwargs": {"net_arch": [128, 128]}}),
    "sbx-tqc": ("sbx-tqc", {"policy_kwargs": {"net_arch": [128, 128]}}),
    "sbx-crossq-default": ("sbx-crossq", {"policy_delay": 3}),
    "sbx-crossq-recipe": ("sbx-crossq", {"policy_delay": 3, "policy_kwargs": {"net_arch": {"pi": [128, 128], "qf": [256, 256]}}}),
}
NUM_ENVS = 4
COMMON = {"batch_size": 256, "train_freq": 1, "gradient_steps": 1, "learning_starts": 1000, "buffer_size": 100_000}
TASK = {"control_period": 0.05, "tau": 30.0, "reference": "centre", "start_half_width": 5.0}


def _timed_env(venv: Any) -> Any:
    from stable_baselines3.common.vec_env import VecEnvWrapper

    class Timed(VecEnvWrapper):
        """Adds up the seconds spent inside the wrapped VecEnv."""

        def __init__(self, v: Any) -> None:
            super().__init__(v)
            self.env_s = 0.0

        def _timed(self, f: Any, *a: Any) -> Any:
            t = time.perf_counter()
            try:
                return f(*a)
            finally:
                self.env_s += time.perf_counter() - t

        def reset(self) -> Any:
            return self._timed(self.venv.reset)

        def step_async(self, actions: Any) -> None:
            self._timed(self.venv.step_async, actions)

        def step_wait(self) -> Any:
            return self._timed(self.venv.step_wait)

    return Timed(venv)


def measure_learner(name: str, steps: int, seed: int) -> dict[str, Any]:
    """Trains `name` for `steps` timed env steps (after a warm-up); its time split."""
    import torch

    from wmr_gym.sb3 import SB3VecEnv
    from wmr_gym.train.algos import make_model

    torch.set_num_threads(1)
    algo, kw = LEARNERS[name]
    env = _timed_env(SB3VecEnv(NUM_ENVS, **TASK))
    try:
        model = make_model(algo, env, seed=seed, hyper={**COMMON, **kw})
        update = {"s": 0.0}
        train = model.train

        def timed_train(*a: Any, **k: Any) -> Any:
            t = time.perf_counter()
            try:
                return train(*a, **k)
            finally:
                update["s"] += time.perf_counter() - t

        model.train = timed_train
        model.learn(COMMON["learning_starts"] + 50 * NUM_ENVS)  # fills the buffer, compiles the update
        env.env_s, update["s"] = 0.0, 0.0
        t0 = time.perf_counter()
        model.learn(steps, reset_num_timesteps=False)
        wall = time.perf_counter() - t0
    finally:
        env.close()
    return {
        "learner": name, "algo": algo, "steps": steps, "wall_s": wall, "steps_per_s": steps / wall,
        "env_s": env.env_s, "update_s": update["s"], "rest_s": wall - env.env_s - update["s"],
    }


def measure_env(backend: str, steps: int) -> dict[str, Any]:
    """Random-action steps of ``SB3VecEnv(4)`` on `backend`: the env's own cost per vector step."""
    import numpy as np

    from wmr_gym.sb3 import SB3VecEnv

    env = SB3VecEnv(NUM_ENVS, backend=backend, **TASK)
    try:
        env.reset()
        rng = np.random.default_rng(0)
        actions = rng.uniform(-1, 1, (steps // NUM_ENVS, NUM_ENVS, 2)).astype(np.float32)
        t0 = time.perf_counter()
        for a in actions:
            env.step(a)
        wall = time.perf_counter() - t0
    finally:
        env.close()
    return {"backend": backend, "vector_steps": len(actions), "us_per_vector_step": 1e6 * wall / len(actions)}


def _child(args: argparse.Namespace) -> None:
    if args.one.startswith("env:"):
        out = measure_env(args.one[4:], args.steps)
    else:
        out = measure_learner(args.one, args.steps, args.seed)
    print(json.dumps(out))


def _cpu() -> str:
    for line in open("/proc/cpuinfo"):
        if line.startswith("model name"):
            return line.split(":", 1)[1].strip()
    return "?"


def main() -> int:
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--steps", type=int, default=3000, help="timed env steps per learner (after the warm-up)")
    p.add_argument("--learners", default=",".join(LEARNERS), help=f"comma-separated, of {', '.join(LEARNERS)}")
    p.add_argument("--xla-threads", type=int, default=1, help="XLA CPU threads of the SBX learners (0: XLA's choice)")
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--json", default=None, help="also write every figure to this file")
    p.add_argument("--one", default=None, help=argparse.SUPPRESS)
    args = p.parse_args()
    if args.one:
        _child(args)
        return 0
    names = [n for n in args.learners.split(",") if n]
    unknown = sorted(set(names) - set(LEARNERS))
    if unknown:
        p.error(f"unknown learners {', '.join(unknown)} (known: {', '.join(LEARNERS)})")
    env = dict(os.environ)
    if args.xla_threads == 1:
        env["XLA_FLAGS"] = f"{env.get('XLA_FLAGS', '')} --xla_cpu_multi_thread_eigen=false intra_op_parallelism_threads=1".strip()
    load0 = os.getloadavg()

    def run(one: str, steps: int) -> dict[str, Any]:
        cmd = [sys.executable, __file__, "--one", one, "--steps", str(steps), "--seed", str(args.seed)]
        done = subprocess.run(cmd, capture_output=True, text=True, env=env, check=False)
        if done.returncode != 0:
            raise SystemExit(f"{one} failed:\n{done.stderr}")
        return json.loads(done.stdout.strip().splitlines()[-1])

    envs = [run(f"env:{b}", 20_000) for b in ("local", "server")]
    rows = [run(n, args.steps) for n in names]
    load1 = os.getloadavg()
    local, server = (e["us_per_vector_step"] for e in envs)
    print(f"CPU {_cpu()}, load average {load0[0]:.2f} at start, {load1[0]:.2f} at end; torch 1 thread, "
          f"XLA {'1 thread' if args.xla_threads == 1 else 'its own threads'}; {NUM_ENVS} envs, batch 256, 1 gradient step per vector step")
    print(f"env alone, per vector step of {NUM_ENVS}: in-process step {local:.0f} us, through the server {server:.0f} us "
          f"(IPC {server - local:.0f} us)")
    print(f"{'learner':<20} {'steps/s':>8} {'x sb3-sac':>9} {'env %':>6} {'update %':>8} {'rest %':>7} {'update ms/grad step':>20}")
    base = next((r["steps_per_s"] for r in rows if r["learner"] == "sb3-sac"), None)
    for r in rows:
        grad_steps = r["steps"] / NUM_ENVS
        ratio = f"{r['steps_per_s'] / base:.2f}" if base else "-"
        print(f"{r['learner']:<20} {r['steps_per_s']:>8.0f} {ratio:>9} {100 * r['env_s'] / r['wall_s']:>6.1f} "
              f"{100 * r['update_s'] / r['wall_s']:>8.1f} {100 * r['rest_s'] / r['wall_s']:>7.1f} {1e3 * r['update_s'] / grad_steps:>20.2f}")
    if args.json:
        with open(args.json, "w") as f:
            json.dump({"cpu": _cpu(), "load": [load0, load1], "env": envs, "learners": rows}, f, indent=1)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
