"""The files of an iceoryx2 namespace that once let anyone hang every node: the
``.global_mgmt`` file is this user's alone (0600, not iceoryx2's 0666), and a truncated one
makes a new client fail at once with an error that names the file and the fix, where it used
to hang every new node for ever."""

from __future__ import annotations

import os
import pathlib
import shutil
import stat
import subprocess
import tempfile
import time
from collections.abc import Callable

import gymnasium as gym
import pytest
from ipc_helpers import remove_shm

import wmr_gym


def test_global_mgmt_is_private_and_a_truncated_one_is_named(
    monkeypatch: pytest.MonkeyPatch, start_server: Callable[..., subprocess.Popen[str]]
) -> None:
    base = tempfile.mkdtemp(prefix="wmrn", dir="/tmp")  # short: iceoryx2's sockets live below
    prefix = f"wmrns{os.getpid()}_"
    monkeypatch.setenv("WMR_GYM_IPC_ROOT", f"{base}/iceoryx2")
    monkeypatch.setenv("WMR_GYM_IPC_PREFIX", prefix)
    name = f"pytest-nsfiles-{os.getpid()}"
    server = start_server(name)
    try:
        env = gym.make("WMR/PoseRegulation-v0", server_name=name, spawn_server=False, timeout_s=5.0)
        env.reset(seed=0)
        (mgmt,) = pathlib.Path("/dev/shm").glob(f"{prefix}*.global_mgmt")
        assert stat.S_IMODE(mgmt.stat().st_mode) == 0o600, oct(mgmt.stat().st_mode)

        os.truncate(mgmt, 0)
        time.sleep(1.1)  # older than a file in creation
        t0 = time.monotonic()
        with pytest.raises(wmr_gym.ServerUnavailable) as e:
            gym.make("WMR/PoseRegulation-v0", server_name=name, spawn_server=False, timeout_s=5.0)
        assert time.monotonic() - t0 < 5.0 + 5.0
        assert str(mgmt) in str(e.value) and "stale zero-byte" in str(e.value), str(e.value)
        # the env attached before goes on, and so does the server
        env.step(env.action_space.sample())
        env.close()
        assert server.poll() is None
    finally:
        server.terminate()
        server.communicate(timeout=20)
        shutil.rmtree(base, ignore_errors=True)
        remove_shm(prefix)
