"""Kill storm driver (run as a script by ``test_kill_storm.py``, or by hand).

Forks clients that each open ``make_vec(NUM_ENVS)`` (64 by default) on server NAME and step it, and kills each with
SIGKILL 0-40 ms after it starts to run (it says so through a pipe, so the fork's own latency on
a loaded machine does not count), PARALLEL at a time, until KILLS were killed: they die while
creating their iceoryx2 node, ports or session, or mid-request, the moments that once wedged a
namespace. Besides, every 10th child is killed 0-40 ms after it has connected
(or 5 s after its start), with a session and mid-request (``late=L`` more kills). Prints one line:
``kills=N late=L connected=M seconds=S``.

Usage: ``python kill_storm.py NAME KILLS [PARALLEL] [SEED] [NUM_ENVS]``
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


def _say(w: int, what: bytes) -> None:
    os.write(w, what + os.getpid().to_bytes(4, "little"))


def _child(name: str, w: int, k: int) -> None:
    try:
        _say(w, b"s")  # running
        v = gym.make_vec("WMR/PoseRegulation-v0", num_envs=k, server_name=name, spawn_server=False, timeout_s=5.0)
        _say(w, b"c")  # connected
        v.reset(seed=0)
        for _ in range(50):
            v.step(np.zeros((k, 2), np.float32))
        v.close()
    finally:
        os._exit(0)


def main(argv: list[str]) -> int:
    name, kills = argv[0], int(argv[1])
    parallel = int(argv[2]) if len(argv) > 2 else 8
    rng = random.Random(int(argv[3]) if len(argv) > 3 else 0)
    k = int(argv[4]) if len(argv) > 4 else 64
    r, w = os.pipe()
    os.set_blocking(r, False)
    live: dict[int, float] = {}  # pid -> when to kill it
    late: set[int] = set()
    done = connected = late_kills = forks = 0
    t0 = time.monotonic()
    buf = b""
    while done < kills:
        while len(live) < parallel:
            pid = os.fork()
            if pid == 0:
                os.close(r)
                _child(name, w, k)
            live[pid] = time.monotonic() + 5.0  # until it says it runs
            forks += 1
            if forks % 10 == 0:
                late.add(pid)
        try:
            buf += os.read(r, 4096)
        except BlockingIOError:
            pass
        while len(buf) >= 5:
            what, pid = buf[:1], int.from_bytes(buf[1:5], "little")
            buf = buf[5:]
            if what == b"s" and pid in live and pid not in late:
                live[pid] = time.monotonic() + rng.uniform(0.0, 0.040)
            elif what == b"c":
                connected += 1
                if pid in live and pid in late:
                    live[pid] = time.monotonic() + rng.uniform(0.0, 0.040)
        now = time.monotonic()
        for pid, at in list(live.items()):
            if now >= at:
                os.kill(pid, signal.SIGKILL)
                os.waitpid(pid, 0)
                del live[pid]
                if pid in late:
                    late.discard(pid)
                    late_kills += 1
                else:
                    done += 1
        time.sleep(0.0005)
    print(f"kills={done} late={late_kills} connected={connected} seconds={time.monotonic() - t0:.1f}", flush=True)
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
