"""A client stopped (SIGSTOP: Ctrl-Z, a debugger, a paused VM) in the middle of its connect
connects once it resumes, however long it was stopped, and never blames the live server.

- Held past the server's cleanup age (10 s) with a long ``timeout_s``: the server's janitor
  removed the folder of a node still in creation (it judged nodes by the age of their files),
  and the client then failed with ``cannot create iceoryx2 node: InternalError``. Now only
  nodes whose process is gone are removed.
- Held past its own ``timeout_s``: the hello got what was left of the deadline, 1 ms, and the
  client said the server was "stopped with SIGSTOP". Now the hello gets at least 1 s.

Each client is stopped 0-4 ms after it starts ``gym.make``, so the stops fall in its node's
creation, its ports or its hello; the clients start one after another, and are held for the
hold time after the last was stopped. Runs on a private server name and namespace."""

from __future__ import annotations

import os
import random
import signal
import subprocess
import sys
import time
from collections.abc import Callable

import pytest

CLIENT = """
import sys, gymnasium as gym, wmr_gym
name, timeout_s = sys.argv[1], float(sys.argv[2])
print('go', flush=True)
try:
    env = gym.make('WMR/PoseRegulation-v0', server_name=name, spawn_server=False, timeout_s=timeout_s)
    env.reset(seed=0)
    env.step(env.action_space.sample())
    print('stepped', flush=True)
except Exception as e:
    print(type(e).__name__, e, flush=True)
"""


@pytest.mark.parametrize(
    ("clients", "timeout_s", "hold_s"),
    [
        pytest.param(16, 100.0, 16.0, id="held-past-the-cleanup-age"),
        pytest.param(12, 5.0, 12.0, id="held-past-its-own-deadline"),
    ],
)
def test_a_client_stopped_during_its_connect_connects_after_it_resumes(
    namespace: dict[str, str],
    start_server: Callable[..., subprocess.Popen[str]],
    clients: int,
    timeout_s: float,
    hold_s: float,
) -> None:
    name = f"pytest-stopped-{os.getpid()}-{clients}"
    server = start_server(name, env=namespace)
    rng = random.Random(clients)
    procs: list[subprocess.Popen[str]] = []
    try:
        for _ in range(clients):  # one after another, so each stop falls where it is meant to
            p = subprocess.Popen(
                [sys.executable, "-c", CLIENT, name, str(timeout_s)],
                env=namespace,
                stdout=subprocess.PIPE,
                stderr=subprocess.PIPE,
                text=True,
            )
            procs.append(p)
            assert p.stdout is not None and p.stdout.readline().strip() == "go"
            time.sleep(rng.uniform(0.0, 0.004))
            p.send_signal(signal.SIGSTOP)
        time.sleep(hold_s)
        assert server.poll() is None
        for p in procs:
            p.send_signal(signal.SIGCONT)
        # read through the pipe's buffer, which holds what came after "go"
        outs = [(p.stdout.read().strip() if p.stdout else "", p.communicate(timeout=120)[1]) for p in procs]
        failed = [(p.returncode, o, e[-500:]) for p, (o, e) in zip(procs, outs) if o != "stepped"]
        assert not failed, f"{len(failed)} of {clients} failed after being stopped {hold_s} s: {failed[:3]}"
    finally:
        for p in procs:
            if p.poll() is None:
                p.send_signal(signal.SIGCONT)
                p.kill()
                p.communicate(timeout=30)
        server.terminate()
        _, err = server.communicate(timeout=30)
    assert server.returncode == 0 and "panic" not in err, err[-3000:]
