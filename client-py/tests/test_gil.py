"""The one-env step keeps the GIL only while its answer is quick (``client-py/src/gil.rs``):
a slow answer lets other Python threads run, threads sharing a session or a server neither
deadlock nor mix up their results, and a step on a closed session still says so."""

from __future__ import annotations

import os
import signal
import subprocess
import threading
import time
from collections.abc import Callable

import gymnasium as gym
import numpy as np
import pytest

import wmr_gym

ZERO = np.zeros(2, dtype=np.float32)


def _wait_stopped(pid: int) -> None:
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


def test_a_slow_one_env_step_lets_other_threads_run(start_server: Callable[..., subprocess.Popen[str]]) -> None:
    name = f"pytest-gil-slow-{os.getpid()}"
    proc = start_server(name)
    env = gym.make("WMR/PoseRegulation-v0", server_name=name, spawn_server=False)
    try:
        env.reset(seed=0)
        env.step(ZERO)  # the quick path works
        proc.send_signal(signal.SIGSTOP)
        _wait_stopped(proc.pid)
        ticks = []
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
        proc.terminate()
        proc.communicate(timeout=20)


def test_threads_sharing_one_session_step_it_in_turn(backend: str) -> None:
    from wmr_gym import _launcher

    session = (
        wmr_gym._core.Session.local(1, {}) if backend == "local" else _launcher.open_session(None, 1, {})
    )
    try:
        session.reset(np.zeros(1, dtype=np.uint32), np.zeros(1, dtype=np.uint64), [None], False)
        errors: list[BaseException] = []
        steps = [0, 0]
        seeds = iter(range(1, 10_000))
        lock = threading.Lock()  # the reset after an episode end, by either thread

        def run(k: int) -> None:
            try:
                for _ in range(400):
                    try:
                        obs, reward, terminated, truncated, applied, success = session.step1(ZERO)
                    except wmr_gym.RequestError as e:  # the other thread ended the episode
                        assert "reset" in str(e).lower(), e
                        with lock:
                            session.reset(np.zeros(1, np.uint32), np.array([next(seeds)], np.uint64), [None], False)
                        continue
                    assert obs.shape == (session.obs_dim,) and np.all(np.isfinite(obs))
                    assert np.isfinite(reward) and applied.shape == (2,)
                    steps[k] += 1
                    if terminated or truncated:
                        with lock:
                            session.reset(np.zeros(1, np.uint32), np.array([next(seeds)], np.uint64), [None], False)
            except BaseException as e:  # noqa: BLE001 - reported below
                errors.append(e)

        threads = [threading.Thread(target=run, args=(k,)) for k in range(2)]
        for t in threads:
            t.start()
        for t in threads:
            t.join(timeout=60)
        assert not any(t.is_alive() for t in threads), "a thread hung"
        assert not errors, errors
        assert min(steps) > 100, steps
    finally:
        session.close()


def test_a_step_on_a_closed_session_says_so(backend: str) -> None:
    env = gym.make("WMR/PoseRegulation-v0", backend=backend)
    env.reset(seed=0)
    session = env.unwrapped._session
    env.close()
    with pytest.raises(wmr_gym.RequestError, match="closed"):
        session.step1(ZERO)
