"""Two users on one machine: run as root, with ``nobody`` as the other user
(through ``runuser``, where the machine allows: skipped otherwise).

- A server that another user runs is refused by name, uid and pid before anything is sent to
  it, even in a namespace both may use, and that server goes on unharmed.
- Each user's default iceoryx2 namespace is their own (a 0700 folder): another user's server
  starts beside this user's servers, and this user's envs go on stepping.

The other user runs the Rust ``wmr-server`` binary that ``cargo test`` builds (a Python
interpreter under /root is out of its reach)."""

from __future__ import annotations

import os
import pathlib
import shutil
import signal
import stat
import subprocess
import tempfile
import time
from collections.abc import Callable, Iterator

import gymnasium as gym
import numpy as np
import pytest
from ipc_helpers import OTHER, other_uid, remove_shm

import wmr_gym

REPO = pathlib.Path(__file__).resolve().parents[3]


def _binary() -> pathlib.Path | None:
    found = [REPO / "target" / p / "wmr-server" for p in ("debug", "release")]
    found = [p for p in found if p.is_file()]
    return max(found, key=lambda p: p.stat().st_mtime) if found else None


pytestmark = pytest.mark.skipif(
    os.geteuid() != 0 or shutil.which("runuser") is None or other_uid() is None or _binary() is None,
    reason="needs root, runuser, a 'nobody' user and a built wmr-server binary (cargo test builds it)",
)


def _as_other() -> list[str]:
    """The command that runs this build's ``wmr-server`` binary as the other user."""
    return ["runuser", "-u", OTHER, "--", str(_binary())]


def _stop(proc: subprocess.Popen[str]) -> str:
    """SIGTERM to the server (runuser's child: runuser itself reports a signal as -15)."""
    children = pathlib.Path(f"/proc/{proc.pid}/task/{proc.pid}/children").read_text().split()
    for child in children or [str(proc.pid)]:
        os.kill(int(child), signal.SIGTERM)
    _, err = proc.communicate(timeout=20)
    return err


@pytest.fixture
def shared_namespace() -> Iterator[dict[str, str]]:
    """A namespace both users may write (a sticky 1777 folder), removed after."""
    base = tempfile.mkdtemp(prefix="wmru", dir="/tmp")
    os.chmod(base, 0o1777)
    prefix = f"wmrtwo{os.getpid()}_"
    yield dict(os.environ, WMR_GYM_IPC_ROOT=f"{base}/iceoryx2", WMR_GYM_IPC_PREFIX=prefix)
    shutil.rmtree(base, ignore_errors=True)
    remove_shm(prefix)


def test_a_server_of_another_user_is_refused_by_uid_and_goes_on(
    shared_namespace: dict[str, str], monkeypatch: pytest.MonkeyPatch, start_server: Callable[..., subprocess.Popen[str]]
) -> None:
    name = f"pytest-foreign-{os.getpid()}"
    other = start_server(name, env=shared_namespace, command=_as_other())
    try:
        for key in ("WMR_GYM_IPC_ROOT", "WMR_GYM_IPC_PREFIX"):
            monkeypatch.setenv(key, shared_namespace[key])
        t0 = time.monotonic()
        with pytest.raises(wmr_gym.ServerUnavailable) as e:
            gym.make("WMR/PoseRegulation-v0", server_name=name, spawn_server=False, timeout_s=5.0)
        took = time.monotonic() - t0
        msg = str(e.value)
        assert f"runs as uid {other_uid()}, not as this user (uid 0)" in msg, msg
        assert "refusing to attach" in msg and name in msg, msg
        assert took < 5.0 + 5.0, f"refused after {took:.1f} s"
        assert other.poll() is None, "the other user's server died"
    finally:
        err = _stop(other)
    assert other.returncode == 0, err
    assert "panic" not in err, err


def test_another_users_server_on_their_default_namespace_starts_beside_ours(
    backend: str, start_server: Callable[..., subprocess.Popen[str]]
) -> None:
    ours = gym.make("WMR/PoseRegulation-v0", backend=backend)
    ours.reset(seed=0)
    env = {k: v for k, v in os.environ.items() if k not in ("WMR_GYM_IPC_ROOT", "WMR_GYM_IPC_PREFIX")}
    uid = other_uid()
    name = f"pytest-other-{os.getpid()}"
    other = start_server(name, env=env, command=_as_other())
    try:
        folder = pathlib.Path(tempfile.gettempdir()) / f"wmr-gym-u{uid}"
        st = folder.stat()
        assert st.st_uid == uid and stat.S_IMODE(st.st_mode) == 0o700, (folder, oct(st.st_mode))
        assert (folder / "iceoryx2").is_dir()
        for _ in range(100):
            ours.step(np.zeros(2, np.float32))
        assert other.poll() is None
    finally:
        err = _stop(other)
        ours.close()
    assert other.returncode == 0, err
