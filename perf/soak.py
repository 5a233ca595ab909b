"""Soak: steps one server flat out for a number of env-steps and prints its resident memory
(RSS) at the start and the end, and the env-steps per second (a benchmark, not a test).

    .venv/bin/python perf/soak.py --steps 1e8 --num-envs 1024

Starts its own server on a private name (in this process's iceoryx2 namespace) and stops it.
The server's RSS is read from ``/proc/<pid>/status`` after the first reset and after the last
step; the random constant disturbance and the default config make every episode different.
"""

from __future__ import annotations

import argparse
import os
import subprocess
import sys
import time

import gymnasium as gym
import numpy as np

import wmr_gym


def rss_kib(pid: int) -> int:
    """Resident set size of `pid`, KiB."""
    with open(f"/proc/{pid}/status") as f:
        return next(int(line.split()[1]) for line in f if line.startswith("VmRSS:"))


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--steps", type=float, default=1e8, help="env-steps in all (default 1e8)")
    ap.add_argument("--num-envs", type=int, default=1024, help="envs of the one vector env (default 1024)")
    a = ap.parse_args()
    name = f"soak-{os.getpid()}"
    server = subprocess.Popen([sys.executable, "-m", "wmr_gym.server", "serve", "--name", name], stdout=subprocess.PIPE, text=True)
    try:
        assert server.stdout is not None and server.stdout.readline().startswith("ready")
        venv = gym.make_vec("WMR/PoseRegulation-v0", num_envs=a.num_envs, server_name=name, spawn_server=False)
        venv.reset(seed=0)
        rng = np.random.default_rng(0)
        actions = rng.uniform(-1, 1, size=(64, a.num_envs, 2)).astype(np.float32)
        start = rss_kib(server.pid)
        batches = int(a.steps // a.num_envs)
        t0 = time.perf_counter()
        for i in range(batches):
            venv.step(actions[i % 64])
        wall = time.perf_counter() - t0
        end = rss_kib(server.pid)
        venv.close()
        print(f"soak: {batches * a.num_envs:.3g} env-steps in {wall:.0f} s ({batches * a.num_envs / wall:.3g}/s), "
              f"{a.num_envs} envs; server RSS {start / 1024:.1f} MiB at the start, {end / 1024:.1f} MiB at the end "
              f"({end / start:.3f}x)")
    finally:
        server.terminate()
        server.wait(30)
    return 0


if __name__ == "__main__":
    sys.exit(main())
