"""make_vec's native vector env and the SB3 VecEnv: shapes, autoreset, terminal observations."""

from __future__ import annotations

import gymnasium as gym
import numpy as np
import pytest
from gymnasium.vector import AutoresetMode

import wmr_gym
from wmr_gym.sb3 import SB3VecEnv

SHORT = {"tau": 1.0, "control_period": 0.1}  # 10-step episodes


def test_make_vec_is_native_and_autoresets_same_step(backend: str) -> None:
    venv = gym.make_vec("WMR/PoseRegulation-v0", num_envs=3, backend=backend, **SHORT)
    try:
        assert isinstance(venv, wmr_gym.PoseRegulationVectorEnv)
        assert venv.metadata["autoreset_mode"] == AutoresetMode.SAME_STEP
        obs, _ = venv.reset(seed=5)
        assert obs.shape == (3, venv.single_observation_space.shape[0])
        assert venv.observation_space.contains(obs)
        for k in range(10):
            obs, rew, term, trunc, info = venv.step(venv.action_space.sample())
            assert rew.shape == (3,) and term.dtype == bool
        assert term.all() and info["_final_obs"].all()
        assert np.allclose(info["final_obs"][0][4], 0.0)  # time to go 0 at tau
        assert np.allclose(obs[:, 4], 1.0)  # reset observations
        assert info["final_info"][1]["metrics"]["steps"] == 10
        # each env gets its own metrics (fetched together): the final centre error is the
        # distance of its own final observation's position
        for i in range(3):
            m = info["final_info"][i]["metrics"]
            dist = float(np.hypot(info["final_obs"][i][0], info["final_obs"][i][1]))
            assert m["final_centre_error_m"] == pytest.approx(dist, rel=1e-5, abs=1e-6), i
    finally:
        venv.close()


def test_vector_seeding_is_reproducible(backend: str) -> None:
    def run() -> np.ndarray:
        venv = wmr_gym.PoseRegulationVectorEnv(2, backend=backend, **SHORT)
        try:
            out = [venv.reset(seed=1)[0]]
            for _ in range(25):
                out.append(venv.step(np.full((2, 2), 0.3, dtype=np.float32))[0])
            return np.array(out)
        finally:
            venv.close()

    assert np.array_equal(run(), run())


def test_sb3_vecenv_terminal_observation(backend: str) -> None:
    venv = SB3VecEnv(4, backend=backend, **SHORT)
    try:
        venv.seed(0)
        obs = venv.reset()
        assert obs.shape == (4, venv.observation_space.shape[0])
        for _ in range(10):
            obs, rew, dones, infos = venv.step(np.zeros((4, 2), dtype=np.float32))
        assert dones.all() and rew.dtype == np.float32
        for i in range(4):
            assert infos[i]["TimeLimit.truncated"] is False
            assert infos[i]["terminal_observation"].shape == obs[i].shape
            assert infos[i]["metrics"]["steps"] == 10
        assert np.allclose(obs[:, 4], 1.0)
    finally:
        venv.close()

