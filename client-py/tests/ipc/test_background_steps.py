"""A session whose steps are costly steps on the server's worker pool while the request loop
answers the other sessions (``wmr-server serve --background-min-step-us``), and
its results are those of a step answered in turn, bit for bit: same observations, rewards,
flags and episode metrics, across episode ends."""

from __future__ import annotations

import os
import subprocess
from collections.abc import Callable

import gymnasium as gym
import numpy as np


TERM = {"amplitude": [0.05, 0.05], "frequency_hz": 0.7, "phase": 0.3}
CONFIG = {"tau": 2.0, "control_period": 0.05, "disturbance": {"kind": "sinusoids", "offset": [0.0, 0.0], "terms": [TERM] * 16}}


def _run(name: str) -> list[tuple[np.ndarray, ...]]:
    """Steps a 96-env session beside another open session for 60 steps (past episode ends)."""
    other = gym.make("WMR/PoseRegulation-v0", server_name=name, spawn_server=False)
    other.reset(seed=5)
    venv = gym.make_vec("WMR/PoseRegulation-v0", num_envs=96, server_name=name, spawn_server=False, **CONFIG)
    rng = np.random.default_rng(0)
    out = []
    obs, _ = venv.reset(seed=11)
    out.append((obs.copy(),))
    for _ in range(60):
        a = rng.uniform(-1, 1, size=(96, 2)).astype(np.float32)
        obs, rew, term, trunc, info = venv.step(a)
        other.step(other.action_space.sample())  # the other session is served meanwhile
        ended = []
        if "final_info" in info:
            m = info["final_info"]["metrics"]
            ended = m["final_centre_error_m"][m["_final_centre_error_m"]]
        out.append((obs.copy(), rew.copy(), term.copy(), trunc.copy(), np.array(ended)))
    venv.close()
    other.close()
    return out


def test_background_steps_equal_steps_answered_in_turn(start_server: Callable[..., subprocess.Popen[str]]) -> None:
    results = {}
    for label, us in (("background", 1), ("in turn", 0)):  # 1 us: every step after the first
        name = f"pytest-bg-{label.replace(' ', '')}-{os.getpid()}"
        server = start_server(name, "--background-min-step-us", str(us))
        try:
            results[label] = _run(name)
        finally:
            server.terminate()
            _, err = server.communicate(timeout=20)
        assert server.returncode == 0 and "panic" not in err, err
    bg, seq = results["background"], results["in turn"]
    assert len(bg) == len(seq) == 61
    assert sum(r[-1].size for r in seq[1:]) > 0, "no episode ended: the test would not cover autoresets"
    for i, (a, b) in enumerate(zip(bg, seq)):
        for x, y in zip(a, b):
            np.testing.assert_array_equal(x, y, err_msg=f"step {i}")
