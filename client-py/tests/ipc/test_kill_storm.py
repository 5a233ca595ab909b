"""Clients killed with SIGKILL at every moment of their life (1500 of them, 0-40 ms after they
start) neither wedge nor take down the server, and leave no node folders and no shared-memory
files behind.

Without the fixes this wedges a namespace after a few hundred kills (iceoryx2-cal retried opening a
zero-byte connection file for ever: ``server/vendor/README.md``), or crashes the server when
two clients die holding borrowed requests (an expired-connection buffer of 1), and leaves one
node folder per killed client. Runs in a namespace of its own, so it can disturb nothing else."""

from __future__ import annotations

import os
import pathlib
import subprocess
import sys
import time
from collections.abc import Callable

import pytest
from ipc_helpers import node_folders, shm_files


KILLS = 1500
STORM = pathlib.Path(__file__).with_name("kill_storm.py")


def test_a_kill_storm_neither_wedges_nor_kills_the_server_and_leaves_nothing_behind(
    namespace: dict[str, str], start_server: Callable[..., subprocess.Popen[str]]
) -> None:
    name = f"pytest-storm-{os.getpid()}"
    server = start_server(name, env=namespace)
    try:
        before = {f.name for f in shm_files(namespace["WMR_GYM_IPC_PREFIX"])}
        storm = subprocess.run(
            [sys.executable, str(STORM), name, str(KILLS), "8"],
            env=namespace,
            capture_output=True,
            text=True,
            timeout=900,
        )
        assert storm.returncode == 0, storm.stderr[-2000:]
        stats = dict(kv.split("=") for kv in storm.stdout.split())
        assert int(stats["kills"]) >= KILLS
        # the storm is real: besides, clients were killed with a session, mid-request
        assert int(stats["late"]) > 0 and int(stats["connected"]) > 0, storm.stdout
        assert server.poll() is None, "the server died in the storm"

        # a new client connects, resets 64 envs and steps them within 10 s
        probe = textwrap_probe(name)
        t0 = time.monotonic()
        out = subprocess.run(
            [sys.executable, "-c", probe], env=namespace, capture_output=True, text=True, timeout=60
        )
        took = time.monotonic() - t0
        assert out.returncode == 0 and "stepped" in out.stdout, out.stderr[-2000:]
        assert took < 10.0 + 5.0, f"the probe took {took:.1f} s"  # 10 s, plus an interpreter start

        # dead clients' node folders and port files are removed (iceoryx2's cleanup, and the
        # server's janitor for what that cleanup misses): only the server's remain
        prefix = namespace["WMR_GYM_IPC_PREFIX"]
        deadline = time.monotonic() + 60
        while (node_folders(namespace) > 1 or len(shm_files(prefix)) > len(before)) and time.monotonic() < deadline:
            time.sleep(0.5)
        assert node_folders(namespace) <= 1, f"{node_folders(namespace)} node folders left after {KILLS} kills"
        new = sorted({f.name for f in shm_files(prefix)} - before)
        assert len(shm_files(prefix)) <= len(before), f"files in /dev/shm 60 s after {KILLS} kills; new: {new}"
    finally:
        server.terminate()
        _, err = server.communicate(timeout=30)
    assert server.returncode == 0, err[-3000:]
    assert "panic" not in err, err[-3000:]


def textwrap_probe(name: str) -> str:
    """A client that steps 64 envs once and says so (the connect itself bounded by 10 s)."""
    return (
        "import gymnasium as gym, numpy as np, wmr_gym\n"
        f"v = gym.make_vec('WMR/PoseRegulation-v0', num_envs=64, server_name={name!r}, spawn_server=False, timeout_s=10)\n"
        "v.reset(seed=1)\n"
        "v.step(np.zeros((64, 2), np.float32))\n"
        "print('stepped')\n"
    )
