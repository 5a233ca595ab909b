"""Fairness between sessions of one server (a benchmark, not a test).

Measures the steps per second of a light client A (one env, default config) stepping alone,
then beside a heavy client B stepping flat out in another process, for several B's:

    .venv/bin/python perf/fairness.py --seconds 4

and prints A's rate beside each B as a ratio of A's rate alone, measured in the same run, on
two servers: one with the default background stepping of big batches (``wmr-server serve
--background-min-step-us``, 200: a session whose last step took that long steps on the worker
pool) and one without (``--background-min-step-us 0``: every request
answered in turn by the request loop, as before). Starts its own servers on private names (in
this process's iceoryx2 namespace) and stops them.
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


def _serve(name: str, extra: list[str]) -> subprocess.Popen[str]:
    server = subprocess.Popen(
        [sys.executable, "-m", "wmr_gym.server", "serve", "--name", name, *extra], stdout=subprocess.PIPE, text=True
    )
    assert server.stdout is not None and server.stdout.readline().startswith("ready")
    return server


def _beside(name: str, env: gym.Env, n: int, cfg: dict, seconds: float) -> float:
    b = subprocess.Popen([sys.executable, "-c", B_SCRIPT, name, str(n), json.dumps(cfg)], stdout=subprocess.PIPE, text=True)
    try:
        assert b.stdout is not None and b.stdout.readline().strip() == "ready"
        return rate(env, seconds)
    finally:
        b.kill()
        b.wait()


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seconds", type=float, default=4.0, help="length of each measurement (default 4)")
    a = ap.parse_args()
    servers = {
        "background": (f"fair-bg-{os.getpid()}", []),
        "in turn": (f"fair-seq-{os.getpid()}", ["--background-min-step-us", "0"]),
    }
    procs = [_serve(name, extra) for name, extra in servers.values()]
    try:
        envs = {k: gym.make("WMR/PoseRegulation-v0", server_name=name, spawn_server=False) for k, (name, _) in servers.items()}
        alone = {k: rate(e, a.seconds) for k, e in envs.items()}
        print("A alone: " + ", ".join(f"{k} {v:,.0f} steps/s" for k, v in alone.items()))
        cases = [
            ("1 env, constant d", 1, {}),
            (f"1 env, {len(HEAVY['terms'])} sinusoid terms", 1, {"disturbance": HEAVY}),
            ("256 envs, constant d", 256, {}),
            (f"256 envs, {len(HEAVY['terms'])} sinusoid terms", 256, {"disturbance": HEAVY}),
            (f"4095 envs, {len(HEAVY['terms'])} sinusoid terms", 4095, {"disturbance": HEAVY}),
        ]
        for label, n, cfg in cases:
            got = {k: _beside(servers[k][0], e, n, cfg, a.seconds) / alone[k] for k, e in envs.items()}
            print(
                f"A beside B ({label}): {got['background']:.3f}x alone with background steps, "
                f"{got['in turn']:.3f}x answered in turn ({got['background'] / got['in turn']:.2f}x)"
            )
        for e in envs.values():
            e.close()
    finally:
        for p in procs:
            p.terminate()
            p.wait(30)
    return 0


if __name__ == "__main__":
    sys.exit(main())
