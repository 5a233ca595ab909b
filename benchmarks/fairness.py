"""Fairness between sessions of one server (issue 11, F9; a benchmark, not a test).

Measures the steps per second of a light client A (one env, default config) stepping alone,
then beside a heavy client B stepping flat out in another process, for several B's:

    .venv/bin/python benchmarks/fairness.py --seconds 4

and prints A's rate beside each B as a ratio of A's rate alone, measured in the same run.
Starts its own server on a private name (in this process's iceoryx2 namespace) and stops it.
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import time

import gymnasium as gym
import numpy as np

import wmr_gym

TERM = {"amplitude": [0.01, 0.01], "frequency_hz": 0.5, "phase": 0.0}
HEAVY = {"kind": "sinusoids", "offset": [0.0, 0.0], "terms": [TERM] * 16}  # MAX_SINUSOID_TERMS (envs/src/limits.rs)

B_SCRIPT = """
import sys, json, numpy as np, gymnasium as gym, wmr_gym
name, n, cfg = sys.argv[1], int(sys.argv[2]), json.loads(sys.argv[3])
v = gym.make_vec('WMR/PoseRegulation-v0', num_envs=n, server_name=name, spawn_server=False, **cfg)
v.reset(seed=0); a = np.zeros((n, 2), np.float32)
print('ready', flush=True)
while True:
    v.step(a)
"""


def rate(env: gym.Env, seconds: float) -> float:
    """Steps per second of `env` over `seconds`."""
    env.reset(seed=0)
    a = np.zeros(2, np.float32)
    n, t0 = 0, time.perf_counter()
    while time.perf_counter() - t0 < seconds:
        _, _, term, trunc, _ = env.step(a)
        if term or trunc:
            env.reset()
        n += 1
    return n / (time.perf_counter() - t0)


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seconds", type=float, default=4.0, help="length of each measurement (default 4)")
    a = ap.parse_args()
    name = f"fair-{os.getpid()}"
    server = subprocess.Popen([sys.executable, "-m", "wmr_gym.server", "serve", "--name", name], stdout=subprocess.PIPE, text=True)
    try:
        assert server.stdout is not None and server.stdout.readline().startswith("ready")
        env = gym.make("WMR/PoseRegulation-v0", server_name=name, spawn_server=False)
        alone = rate(env, a.seconds)
        print(f"A alone: {alone:,.0f} steps/s")
        cases = [
            ("1 env, constant d", 1, {}),
            (f"1 env, {len(HEAVY['terms'])} sinusoid terms", 1, {"disturbance": HEAVY}),
            ("256 envs, constant d", 256, {}),
            (f"256 envs, {len(HEAVY['terms'])} sinusoid terms", 256, {"disturbance": HEAVY}),
            (f"4096 envs, {len(HEAVY['terms'])} sinusoid terms", 4095, {"disturbance": HEAVY}),
        ]
        for label, n, cfg in cases:
            b = subprocess.Popen([sys.executable, "-c", B_SCRIPT, name, str(n), json.dumps(cfg)], stdout=subprocess.PIPE, text=True)
            try:
                assert b.stdout is not None and b.stdout.readline().strip() == "ready"
                beside = rate(env, a.seconds)
            finally:
                b.kill()
                b.wait()
            print(f"A beside B ({label}): {beside:,.0f} steps/s = {beside / alone:.3f}x alone")
        env.close()
    finally:
        server.terminate()
        server.wait(30)
    return 0


if __name__ == "__main__":
    sys.exit(main())
