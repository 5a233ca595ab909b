"""Connect/close churn with kills (run as a script by ``test_churn.py`` and by hand, or imported).

Forks PARALLEL workers that each connect to server NAME, reset and step a ``make_vec(K)`` and
close it, over and over (one *cycle* each), and kills every worker with SIGKILL at a random
moment 0.05-1.5 s into its life, mid-cycle: during its connect, reset, step or close. Killed
workers are replaced until CYCLES cycles were completed and at least one worker was killed per
ten cycles (on a fast machine a worker completes more cycles in its life, so the kills are
counted, not left to chance). Every SAMPLE cycles it samples the
server's resident set (``/proc/<pid>/status``) and the namespace's files in ``/dev/shm``.
Prints one line, ``cycles=N kills=K seconds=S``, then one ``sample cycles=N rss_kib=R shm=F``
line per sample.

Usage: ``python churn.py NAME SERVER_PID PREFIX CYCLES [PARALLEL] [NUM_ENVS] [SEED]``
"""

from __future__ import annotations

import os
import pathlib
import random
import signal
import sys
import time

import gymnasium as gym
import numpy as np

import wmr_gym  # noqa: F401  (imported before forking: a worker only connects)


def _worker(name: str, k: int, w: int) -> None:
    try:
        a = np.zeros((k, 2), np.float32)
        while True:
            v = gym.make_vec("WMR/PoseRegulation-v0", num_envs=k, server_name=name, spawn_server=False, timeout_s=10.0)
            v.reset(seed=0)
            v.step(a)
            v.close()
            os.write(w, b"c")
    finally:
        os._exit(0)


def rss_kib(pid: int) -> int:
    """Resident set of process `pid`, KiB."""
    for line in pathlib.Path(f"/proc/{pid}/status").read_text().splitlines():
        if line.startswith("VmRSS:"):
            return int(line.split()[1])
    return 0


def shm_files(prefix: str) -> int:
    """Files of the namespace's prefix in /dev/shm."""
    return sum(1 for _ in pathlib.Path("/dev/shm").glob(f"{prefix}*"))


def main(argv: list[str]) -> int:
    name, server_pid, prefix, cycles = argv[0], int(argv[1]), argv[2], int(argv[3])
    parallel = int(argv[4]) if len(argv) > 4 else 4
    k = int(argv[5]) if len(argv) > 5 else 16
    rng = random.Random(int(argv[6]) if len(argv) > 6 else 0)
    sample_every = max(cycles // 10, 1)
    r, w = os.pipe()
    os.set_blocking(r, False)
    live: dict[int, float] = {}  # pid -> when to kill it
    done = kills = 0
    samples: list[str] = []
    next_sample = 0
    t0 = time.monotonic()
    min_kills = cycles // 10
    while done < cycles or kills < min_kills:
        while len(live) < parallel:
            pid = os.fork()
            if pid == 0:
                os.close(r)
                _worker(name, k, w)
            live[pid] = time.monotonic() + rng.uniform(0.05, 1.5)
        try:
            done += len(os.read(r, 65536))
        except BlockingIOError:
            pass
        now = time.monotonic()
        for pid, at in list(live.items()):
            if now >= at:
                os.kill(pid, signal.SIGKILL)
                os.waitpid(pid, 0)
                del live[pid]
                kills += 1
        if done >= next_sample:
            samples.append(f"sample cycles={done} rss_kib={rss_kib(server_pid)} shm={shm_files(prefix)}")
            next_sample += sample_every
        time.sleep(0.002)
    for pid in live:
        os.kill(pid, signal.SIGKILL)
        os.waitpid(pid, 0)
        kills += 1
    print(f"cycles={done} kills={kills} seconds={time.monotonic() - t0:.1f}", flush=True)
    for s in samples:
        print(s, flush=True)
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
