"""Kill storm driver (run as a script by ``test_kill_storm.py``, or by hand).

Forks clients that each open ``make_vec(64)`` on server NAME and step it, and kills each with
SIGKILL 0-40 ms after its start, PARALLEL at a time, until KILLS were killed: most die while
connecting, some while creating their iceoryx2 ports or mid-request, the moments that once
wedged a namespace (issue 11, F1). Prints one line: ``kills=N connected=M seconds=S``.

Usage: ``python kill_storm.py NAME KILLS [PARALLEL] [SEED]``
"""

from __future__ import annotations

import os
import random
import signal
import sys
import time

import gymnasium as gym
import numpy as np

import wmr_gym  # noqa: F401  (imported before forking: a child only connects)


def _child(name: str, w: int) -> None:
    try:
        v = gym.make_vec("WMR/PoseRegulation-v0", num_envs=64, server_name=name, spawn_server=False, timeout_s=5.0)
        os.write(w, b"c")  # connected
        v.reset(seed=0)
        for _ in range(50):
            v.step(np.zeros((64, 2), np.float32))
    finally:
        os._exit(0)


def main(argv: list[str]) -> int:
    name, kills = argv[0], int(argv[1])
    parallel = int(argv[2]) if len(argv) > 2 else 8
    rng = random.Random(int(argv[3]) if len(argv) > 3 else 0)
    r, w = os.pipe()
    os.set_blocking(r, False)
    live: dict[int, float] = {}
    done = connected = 0
    t0 = time.monotonic()
    while done < kills:
        while len(live) < parallel:
            pid = os.fork()
            if pid == 0:
                os.close(r)
                _child(name, w)
            live[pid] = time.monotonic() + rng.uniform(0.0, 0.040)
        now = time.monotonic()
        for pid, at in list(live.items()):
            if now >= at:
                os.kill(pid, signal.SIGKILL)
                os.waitpid(pid, 0)
                del live[pid]
                done += 1
        try:
            connected += len(os.read(r, 4096))
        except BlockingIOError:
            pass
        time.sleep(0.001)
    print(f"kills={done} connected={connected} seconds={time.monotonic() - t0:.1f}", flush=True)
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
