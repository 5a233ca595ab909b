"""The server backend's lifecycle and faults: a shared server started on first use that serves
every process, outlives its starter and exits after its idle grace period, attaching to a
server started by hand (which runs until stopped, whatever SIGSTOP/SIGCONT/SIGTSTP), a killed
server reported within 1 s and replaced by the next env, a stopped server reported within the
connect and request timeouts, a client unaffected by another's errors, Ctrl-C during a wait,
and the in-process ``serve`` shutting down on SIGTERM/SIGINT.

Tests that kill or freeze a server use a private server name so other tests never see it."""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import textwrap
import threading
import time

import gymnasium as gym
import numpy as np
import pytest
from ipc_helpers import remove_shm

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


def test_server_is_the_default_started_once_and_exits_after_its_grace_period(
    monkeypatch: pytest.MonkeyPatch,
) -> None:
    monkeypatch.setenv(_launcher.GRACE_ENV, "2")
    name = _private("refcount")
    a = wmr_gym.PoseRegulationEnv(server_name=name)
    b = wmr_gym.PoseRegulationEnv(server_name=name)
    pid = _launcher.spawned_pid(name)
    try:
        assert a._session._native.backend_name == "server"
        assert pid is not None and a._session.server_pid == pid == b._session.server_pid
        a.reset(seed=0)
        b.reset(seed=0)
        a.close()
        assert not _gone(pid) and b.step(ZERO)[0].shape == b.observation_space.shape
    finally:
        a.close()
        b.close()
    closed = time.monotonic()
    assert not _gone(pid), "the server exited at once instead of after its grace period"
    assert _wait_gone(pid, 2.0 + 15.0), "the idle server never exited"
    assert time.monotonic() - closed >= 1.0
    assert _launcher.spawned_pid(name) is None


#: Process A of the shared-server test: opens an env on a name (starting the server), prints
#: the server's pid, steps until told to stop on stdin, then exits (or is killed).
_STARTER = """
import sys, wmr_gym
import numpy as np
from wmr_gym import _launcher
env = wmr_gym.PoseRegulationEnv(server_name=sys.argv[1])
env.reset(seed=0)
env.step(np.zeros(2, dtype=np.float32))
print(_launcher.spawned_pid(sys.argv[1]), flush=True)
sys.stdin.readline()
"""


@pytest.mark.parametrize("how", ["exit", "kill"])
def test_a_started_server_outlives_its_starter_while_others_are_attached(how: str) -> None:
    name = _private(f"shared-{how}")
    env = dict(os.environ, **{_launcher.GRACE_ENV: "2"})
    a = subprocess.Popen(
        [sys.executable, "-c", _STARTER, name],
        stdin=subprocess.PIPE,
        stdout=subprocess.PIPE,
        text=True,
        env=env,
    )
    assert a.stdin is not None and a.stdout is not None
    pid = int(a.stdout.readline())
    b = wmr_gym.PoseRegulationEnv(server_name=name, spawn_server=False)
    try:
        assert b._session.server_pid == pid
        b.reset(seed=1)
        b.step(ZERO)
        if how == "exit":
            a.stdin.close()
        else:
            a.kill()
        assert a.wait(30) is not None
        a.stdout.close()
        if how == "kill":
            a.stdin.close()
        # B keeps stepping well past the grace period: A's end did not take the server down
        t0 = time.monotonic()
        while time.monotonic() - t0 < 3.0:
            obs, _, terminated, truncated, _ = b.step(ZERO)
            assert b.observation_space.contains(obs)
            if terminated or truncated:
                b.reset()
            time.sleep(0.01)
        assert not _gone(pid)
    finally:
        b.close()
    assert not _gone(pid), "the server exited at once instead of after its grace period"
    assert _wait_gone(pid, 2.0 + 15.0), "the server outlived its grace period without clients"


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


def test_a_server_in_another_iceoryx2_namespace_is_invisible(tmp_path) -> None:
    """Processes with another ``WMR_GYM_IPC_ROOT`` / ``WMR_GYM_IPC_PREFIX`` (another test run,
    another user) neither see this namespace's server nor disturb it."""
    name = _private("ns")
    proc = _serve(name)
    code = textwrap.dedent(f"""
        import wmr_gym
        try:
            wmr_gym.PoseRegulationEnv(server_name={name!r}, spawn_server=False, timeout_s=0.3)
        except wmr_gym.ServerUnavailable:
            print("unavailable")
    """)
    prefix = f"other{os.getpid()}_"
    other = {**os.environ, "WMR_GYM_IPC_ROOT": str(tmp_path / "iceoryx2"), "WMR_GYM_IPC_PREFIX": prefix}
    try:
        out = subprocess.run([sys.executable, "-c", code], env=other, capture_output=True, text=True, timeout=60)
        assert out.stdout.strip() == "unavailable", out.stderr
        assert (tmp_path / "iceoryx2").is_dir(), "the other namespace's root was used"
        env = wmr_gym.PoseRegulationEnv(server_name=name, spawn_server=False)  # ours still serves
        env.reset(seed=1)
        env.step(ZERO)
        env.close()
    finally:
        code_, err = _finish(proc, signal.SIGTERM)
        remove_shm(prefix)  # the other namespace's files (iceoryx2 keeps its global one)
    assert code_ == 0, err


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
    # the package installs the `wmr-server` command the error messages tell users to run
    script = os.path.join(os.path.dirname(sys.executable), "wmr-server")
    assert os.access(script, os.X_OK), f"no {script}"
    cmd = subprocess.run([script, "serve", "--help"], capture_output=True)
    assert cmd.returncode == 0 and b"--idle-exit-s" in cmd.stdout, cmd
    assert name.returncode == 2 and b"bad/name" in name.stderr


def test_a_taken_name_is_answered_typed_and_the_launcher_attaches() -> None:
    """A second server on a served name says ``taken NAME VERSION`` and exits with 3; the
    launcher reads that (no words of the message) and attaches to the server that serves."""
    name = _private("taken")
    first = _serve(name)
    try:
        second = subprocess.run(
            [sys.executable, "-m", "wmr_gym.server", "serve", "--name", name], capture_output=True, text=True, timeout=30
        )
        assert second.returncode == 3, second
        assert second.stdout.split() == ["taken", name, str(wmr_gym.PROTOCOL_VERSION)], second.stdout
        with pytest.raises(_launcher._NameTaken):
            _launcher._start(name, [])
        env = wmr_gym.PoseRegulationEnv(server_name=name)
        try:
            assert env._session.server_pid == first.pid
        finally:
            env.close()
    finally:
        _finish(first, signal.SIGTERM)


def test_a_started_server_nobody_uses_exits_after_its_grace_period() -> None:
    # the starter is killed before it could close anything, let alone stop the server
    name = _private("orphan")
    script = textwrap.dedent(
        f"""
        import sys, time, wmr_gym
        from wmr_gym import _launcher
        env = wmr_gym.PoseRegulationEnv(server_name={name!r})
        env.reset(seed=0)
        print(_launcher.spawned_pid({name!r}), flush=True)
        time.sleep(60)
        """
    )
    env = dict(os.environ, **{_launcher.GRACE_ENV: "1"})
    parent = subprocess.Popen([sys.executable, "-c", script], stdout=subprocess.PIPE, text=True, env=env)
    assert parent.stdout is not None
    pid = int(parent.stdout.readline())
    parent.kill()
    parent.wait()
    parent.stdout.close()
    assert _wait_gone(pid, 1.0 + 15.0), f"server {pid} outlived its grace period"


def test_a_started_server_outlives_the_interpreter_then_exits_after_its_grace_period() -> None:
    name = _private("atexit")
    script = textwrap.dedent(
        f"""
        import wmr_gym
        from wmr_gym import _launcher
        env = wmr_gym.PoseRegulationEnv(server_name={name!r})
        env.reset(seed=0)
        print(_launcher.spawned_pid({name!r}), flush=True)
        """
    )
    env = dict(os.environ, **{_launcher.GRACE_ENV: "3"})
    out = subprocess.run([sys.executable, "-c", script], capture_output=True, text=True, timeout=60, env=env)
    assert out.returncode == 0, out.stderr
    pid = int(out.stdout)
    assert not _gone(pid), "the server did not outlive the interpreter that started it"
    # another process can attach to it meanwhile
    env2 = wmr_gym.PoseRegulationEnv(server_name=name, spawn_server=False)
    try:
        env2.reset(seed=0)
        env2.step(ZERO)
    finally:
        env2.close()
    assert _wait_gone(pid, 3.0 + 15.0), "the server outlived its grace period"


def test_a_server_started_by_hand_ignores_stop_cont_and_tstp() -> None:
    name = _private("stopcont")
    proc = _serve(name)
    try:
        env = wmr_gym.PoseRegulationEnv(server_name=name, spawn_server=False)
        env.reset(seed=0)
        for sigs in ((signal.SIGTSTP,), (signal.SIGSTOP, signal.SIGCONT), (signal.SIGCONT,)):
            for sig in sigs:
                proc.send_signal(sig)
                time.sleep(0.2)
            env.step(ZERO)
        env.close()
        time.sleep(0.5)
        assert proc.poll() is None, "the server stopped on a job-control signal"
    finally:
        code, err = _finish(proc, signal.SIGTERM)
    assert code == 0 and "shut down on a signal" in err, (code, err)


def _wait_stopped(pid: int) -> None:
    """Waits until every thread of `pid` is stopped (kill() returns before the stop)."""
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
            return
        time.sleep(0.01)
    raise AssertionError("the server did not stop")


def test_a_stopped_server_makes_make_and_step_raise_within_their_timeouts() -> None:
    name = _private("stalled")
    proc = _serve(name)
    env = None
    try:
        env = gym.make("WMR/PoseRegulation-v0", server_name=name, request_timeout_s=2.0)
        env.reset(seed=0)
        proc.send_signal(signal.SIGSTOP)
        _wait_stopped(proc.pid)
        t0 = time.monotonic()
        with pytest.raises(wmr_gym.ServerTimeout, match=f"pid {proc.pid}") as e:
            env.step(ZERO)
        assert time.monotonic() - t0 < 2.0 + 5.0
        assert name in str(e.value) and isinstance(e.value, TimeoutError)
        with pytest.raises(wmr_gym.RequestError, match="closed"):
            env.step(ZERO)
        # a new env on the stopped server: bounded by timeout_s (plus a server start attempt)
        for spawn in (False, True):
            t0 = time.monotonic()
            with pytest.raises(wmr_gym.ServerUnavailable, match=f"pid {proc.pid}"):
                gym.make("WMR/PoseRegulation-v0", server_name=name, spawn_server=spawn, timeout_s=1.0)
            assert time.monotonic() - t0 < 1.0 + 10.0, spawn
    finally:
        proc.send_signal(signal.SIGCONT)
        if env is not None:
            env.close()
        _finish(proc, signal.SIGTERM)


def test_a_slow_one_env_step_lets_other_threads_run() -> None:
    # the one-env step keeps the GIL only while its answer is quick (client-py/src/gil.rs)
    name = _private("gil-slow")
    proc = _serve(name)
    env = gym.make("WMR/PoseRegulation-v0", server_name=name, spawn_server=False)
    try:
        env.reset(seed=0)
        env.step(ZERO)  # the quick path
        proc.send_signal(signal.SIGSTOP)
        _wait_stopped(proc.pid)
        ticks: list[float] = []
        stop = threading.Event()

        def count() -> None:  # pure Python: runs only while the step has let the GIL go
            while not stop.is_set():
                ticks.append(time.monotonic())
                time.sleep(0.001)

        def wake() -> None:
            time.sleep(0.5)
            proc.send_signal(signal.SIGCONT)

        counter = threading.Thread(target=count)
        counter.start()
        threading.Thread(target=wake, daemon=True).start()
        t0 = time.monotonic()
        obs, *_ = env.step(ZERO)  # waits ~0.5 s on the stopped server
        waited = time.monotonic() - t0
        stop.set()
        counter.join()
        during = [t for t in ticks if t0 < t < t0 + waited]
        assert waited > 0.3, waited
        assert len(during) > 50, f"the other thread ran {len(during)} times in a {waited:.2f} s step"
        assert obs.shape == env.observation_space.shape and np.all(np.isfinite(obs))
    finally:
        proc.send_signal(signal.SIGCONT)
        env.close()
        _finish(proc, signal.SIGTERM)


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
# the connect to the stopped server (a hello that gets no answer) is interrupted too, long
# before its 30 s timeout
threading.Thread(target=interrupt, daemon=True).start()
t0 = time.monotonic()
try:
    wmr_gym.PoseRegulationEnv(server_name=name, spawn_server=False, timeout_s=30.0)
    print("the connect returned: no KeyboardInterrupt")
except KeyboardInterrupt:
    print("KeyboardInterrupt in the connect" if time.monotonic() - t0 < 5.0 else "late")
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
    lines = r.stdout.strip().splitlines()[-2:]
    assert lines == ["KeyboardInterrupt", "KeyboardInterrupt in the connect"], (r.returncode, r.stdout, r.stderr)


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
