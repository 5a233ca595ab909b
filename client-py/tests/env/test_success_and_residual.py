"""``info["is_success"]`` on every step of the single, native vector and SB3 envs, and the
residual mode: a zero correction is the baseline, a correction changes the command."""

from __future__ import annotations

import gymnasium as gym
import numpy as np
import pytest

import wmr_gym  # noqa: F401  (registers the ids)
from wmr_gym.baselines import STC
from wmr_gym.sb3 import SB3VecEnv
from wmr_gym.vector import PoseRegulationVectorEnv, final_metrics

CFG = {"tau": 15.0, "start_half_width": 1.0}


def test_single_env_reports_success_on_every_step(backend: str) -> None:
    env = gym.make("WMR/PoseRegulation-v0", backend=backend, **CFG)
    try:
        obs, _ = env.reset(seed=0)
        flags = []
        while True:
            obs, _, term, trunc, info = env.step(STC().predict(obs)[0])
            assert isinstance(info["is_success"], bool)
            flags.append(info["is_success"])
            if term or trunc:
                break
        m = info["metrics"]
        assert flags[-1] == (m["final_centre_error_m"] <= 0.05 and abs(m["final_orientation_error_deg"]) <= 5.0)
        assert flags[-1] and not flags[0]
        # a random policy does not succeed
        env.reset(seed=1)
        _, _, _, _, info = env.step(env.action_space.sample())
        assert info["is_success"] is False
    finally:
        env.close()


def test_vector_and_sb3_envs_report_success(backend: str) -> None:
    venv = PoseRegulationVectorEnv(3, backend=backend, **CFG)
    sb3 = SB3VecEnv(3, backend=backend, **CFG)
    try:
        venv.reset(seed=0)
        sb3.seed(0)
        sb3.reset()
        n = venv.task_spec["episode_steps"]
        for k in range(n):
            _, _, term, _, info = venv.step(STC().predict(np.zeros((3, 1)))[0])
            assert info["is_success"].dtype == np.bool_ and info["is_success"].shape == (3,)
            sb3.step_async(STC().predict(np.zeros((3, 1)))[0])
            _, _, dones, infos = sb3.step_wait()
            assert all(isinstance(i["is_success"], bool) for i in infos)
        assert term.all() and dones.all()
        assert info["is_success"].all(), "STC reaches 5 cm / 5 deg from 1 m in 15 s"
        assert info["final_info"]["is_success"].all() and info["final_info"]["_is_success"].all()
        assert all(i["is_success"] for i in infos)
    finally:
        venv.close()
        sb3.close()


@pytest.mark.parametrize("kind", ["pi", "stc"])
def test_residual_zero_correction_is_the_baseline(backend: str, kind: str) -> None:
    from wmr_gym.baselines import PI

    base = gym.make("WMR/PoseRegulation-v0", backend=backend, **CFG)
    res = gym.make("WMR/PoseRegulation-v0", backend=backend, residual=kind, **CFG)
    policy = PI() if kind == "pi" else STC()
    try:
        ob, _ = base.reset(seed=7)
        orr, _ = res.reset(seed=7)
        zero = np.zeros(2, np.float32)
        while True:
            ob, rb, tb, _, ib = base.step(policy.predict(ob)[0])
            orr, rr, tr, _, ir = res.step(zero)
            assert np.array_equal(ob, orr) and rb == rr and tb == tr
            assert np.array_equal(ib["applied_action"], ir["applied_action"])
            if tb:
                break
        assert ib["metrics"] == ir["metrics"]
        # a full correction moves the command by residual_scale (default 0.2) of the limits
        res.reset(seed=7)
        base.reset(seed=7)
        _, _, _, _, ib = base.step(policy.predict(ob)[0])
        _, _, _, _, ir = res.step(np.array([-1.0, -1.0], np.float32))
        delta = ir["applied_action"] - ib["applied_action"]
        assert np.all(delta <= 0) and np.all(delta >= -0.2 - 1e-6) and delta.min() < -0.1
    finally:
        base.close()
        res.close()


def test_residual_mode_refuses_a_bad_scale_by_name(backend: str) -> None:
    with pytest.raises(Exception, match="residual_scale"):
        gym.make("WMR/PoseRegulation-v0", backend=backend, residual="stc", residual_scale=-1.0)
    with pytest.raises(Exception, match="lqr.*pi.*stc"):
        gym.make("WMR/PoseRegulation-v0", backend=backend, residual="lqr")


def test_residual_mode_in_a_batch_is_served_per_env(backend: str) -> None:
    """The native vector env in residual mode: zero corrections give each env STC's episode."""
    base = PoseRegulationVectorEnv(4, backend=backend, **CFG)
    res = PoseRegulationVectorEnv(4, backend=backend, residual="stc", **CFG)
    try:
        ob, _ = base.reset(seed=3)
        orr, _ = res.reset(seed=3)
        zero = np.zeros((4, 2), np.float32)
        for _ in range(base.task_spec["episode_steps"]):
            ob, rb, tb, _, ib = base.step(STC().predict(ob)[0])
            orr, rr, tr, _, ir = res.step(zero)
            assert np.array_equal(ob, orr) and np.array_equal(rb, rr) and np.array_equal(tb, tr)
        assert tb.all()
        assert [final_metrics(ib, i) for i in range(4)] == [final_metrics(ir, i) for i in range(4)]
    finally:
        base.close()
        res.close()
