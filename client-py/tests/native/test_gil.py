"""The one-env step keeps the GIL only while its answer is quick (``client-py/src/gil.rs``):
threads sharing a session neither deadlock nor mix up their results, and a step on a closed
session still says so. That a slow answer lets other Python threads run is tested with the
other stopped-server cases in ``test_server.py``."""

from __future__ import annotations

import threading

import gymnasium as gym
import numpy as np
import pytest

import wmr_gym

ZERO = np.zeros(2, dtype=np.float32)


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
                        obs, reward, terminated, truncated, applied, success, metrics = session.step1(ZERO)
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
