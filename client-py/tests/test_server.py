"""The server backend's lifecycle and faults: a server started on first use and stopped with its
last env, attaching to a server started by hand, a killed server reported within 1 s and
replaced by the next env, a client unaffected by another's errors, Ctrl-C during a wait, and
the in-process ``serve`` shutting down on SIGTERM/SIGINT and when its parent dies.

Tests that kill or freeze a server use a private server name so other tests never see it."""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import textwrap
import threading
import time

import numpy as np
import pytest

import wmr_gym
from wmr_gym import _launcher

ZERO = np.zeros(2, dtype=np.float32)


def _private(tag: str) -> str:
    return f"pytest-{tag}-{os.getpid()}"


def _gone(pid: int) -> bool:
    """True once `pid` has exited (a zombie nobody reaped counts as exited)."""
    try:
        with open(f"/proc/{pid}/stat") as f:
            return f.read().rsplit(")", 1)[1].split()[0] in ("Z", "X")
    except FileNotFoundError:
        return True


def _wait_gone(pid: int, limit_s: float = 10.0) -> bool:
    deadline = time.monotonic() + limit_s
    while time.monotonic() < deadline:
        if _gone(pid):
            return True
        time.sleep(0.02)
    return _gone(pid)


def _serve(name: str) -> subprocess.Popen[str]:
    """``python -m wmr_gym.server serve --name NAME`` started by hand, after its ready line."""
    proc = subprocess.Popen(
        [sys.executable, "-m", "wmr_gym.server", "serve", "--name", name],
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
    )
    assert proc.stdout is not None
    line = proc.stdout.readline()
    assert line.split() == ["ready", name, str(wmr_gym.PROTOCOL_VERSION)], line
    return proc


def _finish(proc: subprocess.Popen[str], sig: int) -> tuple[int, str]:
    proc.send_signal(sig)
    _, err = proc.communicate(timeout=10)
    return proc.returncode, err


def test_server_is_the_default_started_once_and_stopped_with_the_last_env() -> None:
    name = _private("refcount")
    a = wmr_gym.PoseRegulationEnv(server_name=name)
    b = wmr_gym.PoseRegulationEnv(server_name=name)
    pid = _launcher.spawned_pid(name)
    try:
        assert a._session._native.backend_name == "server"
        assert pid is not None
        assert _launcher.spawned_pid(name) == pid  # one server for both
        a.reset(seed=0)
        b.reset(seed=0)
        a.close()
        assert not _gone(pid) and b.step(ZERO)[0].shape == b.observation_space.shape
    finally:
        a.close()
        b.close()
    assert _gone(pid) and _launcher.spawned_pid(name) is None


def test_attaches_to_a_server_started_by_hand_and_leaves_it_running() -> None:
    name = _private("byhand")
    proc = _serve(name)
    try:
        env = wmr_gym.PoseRegulationEnv(server_name=name, spawn_server=False)
        env.reset(seed=1)
        env.step(ZERO)
        assert _launcher.spawned_pid(name) is None
        env.close()
        assert proc.poll() is None
    finally:
        code, err = _finish(proc, signal.SIGTERM)
    assert code == 0, err
    with pytest.raises(wmr_gym.ServerUnavailable):
        wmr_gym.PoseRegulationEnv(server_name=name, spawn_server=False, timeout_s=0.05)


@pytest.mark.parametrize("sig", [signal.SIGTERM, signal.SIGINT])
def test_in_process_serve_shuts_down_cleanly_on_signals(sig: int) -> None:
    name = _private(f"sig{int(sig)}")
    proc = _serve(name)
    code, err = _finish(proc, sig)
    assert code == 0 and "shut down on a signal" in err, (code, err)
    again = _serve(name)  # its resources were released: the name serves again
    _finish(again, signal.SIGTERM)


def test_run_server_cli_exit_codes() -> None:
    ok = subprocess.run([sys.executable, "-m", "wmr_gym.server", "--version"], capture_output=True)
    bad = subprocess.run([sys.executable, "-m", "wmr_gym.server", "nope"], capture_output=True)
    name = subprocess.run(
        [sys.executable, "-m", "wmr_gym.server", "serve", "--name", "bad/name"], capture_output=True
    )
    assert ok.returncode == 0 and b"wmr-server" in ok.stdout
    assert bad.returncode == 2 and b"nope" in bad.stderr
    assert name.returncode == 2 and b"bad/name" in name.stderr


def test_started_server_exits_when_its_parent_is_killed() -> None:
    script = textwrap.dedent(
        f"""
        import sys, time, wmr_gym
        from wmr_gym import _launcher
        env = wmr_gym.PoseRegulationEnv(server_name={_private('orphan')!r})
        env.reset(seed=0)
        print(_launcher.spawned_pid({_private('orphan')!r}), flush=True)
        time.sleep(60)
        """
    )
    parent = subprocess.Popen([sys.executable, "-c", script], stdout=subprocess.PIPE, text=True)
    assert parent.stdout is not None
    pid = int(parent.stdout.readline())
    parent.kill()
    parent.wait()
    parent.stdout.close()
    assert _wait_gone(pid), f"server {pid} outlived its killed parent"


def test_started_server_stops_at_interpreter_exit_without_close() -> None:
    script = textwrap.dedent(
        f"""
        import wmr_gym
        from wmr_gym import _launcher
        env = wmr_gym.PoseRegulationEnv(server_name={_private('atexit')!r})
        env.reset(seed=0)
        print(_launcher.spawned_pid({_private('atexit')!r}), flush=True)
        """
    )
    out = subprocess.run([sys.executable, "-c", script], capture_output=True, text=True, timeout=60)
    assert out.returncode == 0, out.stderr
    assert _gone(int(out.stdout)), "the server outlived the interpreter"


def test_killed_server_raises_within_1s_and_a_fresh_env_starts_a_new_one() -> None:
    name = _private("kill")
    env = wmr_gym.PoseRegulationEnv(server_name=name)
    fresh = None
    try:
        env.reset(seed=0)
        env.step(ZERO)
        pid = _launcher.spawned_pid(name)
        assert pid is not None
        os.kill(pid, signal.SIGKILL)
        t0 = time.monotonic()
        with pytest.raises(wmr_gym.ServerDied):
            env.step(ZERO)
        assert time.monotonic() - t0 < 1.0
        with pytest.raises(wmr_gym.RequestError, match="closed"):
            env.step(ZERO)
        # a fresh env (made before the dead one is closed) starts a new server and works
        fresh = wmr_gym.PoseRegulationEnv(server_name=name)
        new_pid = _launcher.spawned_pid(name)
        assert new_pid is not None and new_pid != pid
        env.close()  # the dead env's lease must not stop the new server
        fresh.reset(seed=0)
        for _ in range(5):
            obs, *_ = fresh.step(ZERO)
        assert fresh.observation_space.contains(obs)
        assert not _gone(new_pid)
    finally:
        env.close()
        if fresh is not None:
            fresh.close()


def test_a_second_client_keeps_working_while_another_errs() -> None:
    def rollout(env: wmr_gym.PoseRegulationEnv, bad: wmr_gym.PoseRegulationEnv | None) -> np.ndarray:
        obs = [env.reset(seed=4)[0]]
        for k in range(30):
            if bad is not None:
                with pytest.raises(wmr_gym.RequestError, match="finite"):
                    bad.step(np.array([0.0, np.inf], dtype=np.float32))
                with pytest.raises(wmr_gym.RequestError, match="shape"):
                    bad.step(np.zeros((2, 2), dtype=np.float32))
                if k == 10:
                    with pytest.raises(wmr_gym.RequestError, match="bogus"):
                        bad.reset(seed=0, options={"bogus": 1})
                    bad.reset(seed=0)
            obs.append(env.step(np.full(2, 0.4, dtype=np.float32))[0])
        return np.array(obs)

    good, bad = wmr_gym.PoseRegulationEnv(), wmr_gym.PoseRegulationEnv()
    try:
        bad.reset(seed=0)
        disturbed = rollout(good, bad)
        bad.step(ZERO)  # the erring client is still usable too
        alone = rollout(good, None)
    finally:
        good.close()
        bad.close()
    assert np.array_equal(disturbed, alone)


#: Run in a fresh interpreter by the Ctrl-C test: a server is stopped (alive but silent), a
#: step waits on it, and a SIGINT must end the wait with KeyboardInterrupt.
_CTRL_C_SCRIPT = """
import os, signal, sys, threading, time
import numpy as np
import wmr_gym
from wmr_gym import _launcher

# Python only installs its Ctrl-C handler when SIGINT is not ignored at start, and a shell
# starts background jobs (nohup, CI runners) with SIGINT ignored: install it, as a terminal has
signal.signal(signal.SIGINT, signal.default_int_handler)
name = sys.argv[1]
env = wmr_gym.PoseRegulationEnv(server_name=name)
pid = _launcher.spawned_pid(name)
env.reset(seed=0)
os.kill(pid, signal.SIGSTOP)
# kill() returns before the stop: wait until every server thread is stopped
deadline = time.monotonic() + 5.0
while time.monotonic() < deadline:
    states = []
    for tid in os.listdir(f"/proc/{pid}/task"):
        try:
            with open(f"/proc/{pid}/task/{tid}/stat") as f:
                states.append(f.read().rsplit(")", 1)[1].split()[0])
        except FileNotFoundError:
            pass
    if states and all(st in ("T", "t") for st in states):
        break
    time.sleep(0.001)
else:
    sys.exit("the server did not stop")

def interrupt():
    time.sleep(0.3)
    os.kill(os.getpid(), signal.SIGINT)
    time.sleep(10.0)  # a lost interrupt: wake the server so the step returns, not hangs
    os.kill(pid, signal.SIGCONT)

threading.Thread(target=interrupt, daemon=True).start()
try:
    env.step(np.zeros(2, dtype=np.float32))
    print("the step returned: no KeyboardInterrupt")
except KeyboardInterrupt:
    print("KeyboardInterrupt")
finally:
    os.kill(pid, signal.SIGCONT)
    env.close()
"""


def test_ctrl_c_during_a_wait_raises_keyboard_interrupt() -> None:
    # In a fresh interpreter whose SIGINT handler is Python's own, whatever the test runner
    # inherited (signal dispositions are process-wide).
    r = subprocess.run(
        [sys.executable, "-c", _CTRL_C_SCRIPT, _private("sigint")],
        capture_output=True,
        text=True,
        timeout=60,
    )
    assert r.stdout.strip().splitlines()[-1:] == ["KeyboardInterrupt"], (r.returncode, r.stdout, r.stderr)


def test_vector_nan_names_the_env() -> None:
    venv = wmr_gym.PoseRegulationVectorEnv(4)
    try:
        venv.reset(seed=0)
        a = np.zeros((4, 2), dtype=np.float32)
        a[2, 1] = np.nan
        with pytest.raises(wmr_gym.RequestError, match="env 2"):
            venv.step(a)
        with pytest.raises(wmr_gym.RequestError, match="dtype"):
            venv.step(np.zeros((4, 2), dtype=np.int64))
        venv.step(np.zeros((4, 2), dtype=np.float64))  # any float dtype is accepted
    finally:
        venv.close()
