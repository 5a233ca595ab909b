"""Baselines run server-side through predict(); bad inputs raise exceptions naming the problem."""

from __future__ import annotations

import numpy as np
import pytest

import wmr_gym
from wmr_gym.baselines import PI, STC


@pytest.mark.parametrize("policy", [PI(), STC()])
def test_baseline_reaches_the_paper_goal(policy: object, backend: str) -> None:
    env = wmr_gym.PoseRegulationEnv(backend=backend, v_max=50.0, w_max=50.0)
    try:
        obs, _ = env.reset(seed=0, options={"scenario": "fig7-p1"})
        done = False
        while not done:
            action, _ = policy.predict(obs)  # type: ignore[attr-defined]
            obs, _, term, trunc, info = env.step(action)
            done = term or trunc
        m = info["metrics"]
        assert m["steps"] == 6000 and m["final_centre_error_m"] < 0.05, m
    finally:
        env.close()


def test_bad_actions_raise_naming_the_problem(backend: str) -> None:
    env = wmr_gym.PoseRegulationEnv(backend=backend)
    try:
        env.reset(seed=0)
        with pytest.raises(wmr_gym.RequestError, match="finite"):
            env.step(np.array([np.nan, 0.0], dtype=np.float32))
        with pytest.raises(wmr_gym.RequestError, match="shape"):
            env.step(np.zeros(3, dtype=np.float32))
        with pytest.raises(wmr_gym.RequestError, match="dtype"):
            env.step(np.array(["a", "b"]))
        env.step(np.zeros(2, dtype=np.float32))  # still usable
        with pytest.raises(wmr_gym.RequestError, match="tua"):
            env.reset(seed=0, options={"tua": 3})
        with pytest.raises(wmr_gym.RequestError, match="fig9"):
            env.reset(seed=0, options={"scenario": "fig9"})
        with pytest.raises(wmr_gym.RequestError, match="arena_radiu"):
            wmr_gym.PoseRegulationEnv(backend=backend, arena_radiu=3.0)
    finally:
        env.close()


def test_close_is_idempotent(backend: str) -> None:
    env = wmr_gym.PoseRegulationEnv(backend=backend)
    env.close()
    env.close()
    with pytest.raises(wmr_gym.RequestError, match="closed"):
        env.reset(seed=0)


def test_render_rgb_array(backend: str) -> None:
    env = wmr_gym.PoseRegulationEnv(backend=backend, render_mode="rgb_array")
    try:
        env.reset(seed=0)
        for _ in range(20):
            env.step(np.array([0.5, 0.2], dtype=np.float32))
        img = env.render()
        assert img is not None and img.dtype == np.uint8 and img.shape[2] == 3
        assert img.std() > 5  # something was drawn
    finally:
        env.close()


def test_baseline_actions_fail_clearly_in_other_envs() -> None:
    import gymnasium as gym

    from wmr_gym.baselines import STC

    action, _ = STC().predict(np.zeros(13, dtype=np.float32))
    with pytest.raises(TypeError, match="STC baseline action"):
        np.clip(action, -1.0, 1.0)
    with pytest.raises(TypeError, match="only drives wmr-gym envs"):
        _ = action * 2.0
    assert "STC" in repr(action)
    other = gym.make("Pendulum-v1")
    try:
        other.reset(seed=0)
        with pytest.raises(TypeError, match="baseline action"):
            other.step(action[:1])
    finally:
        other.close()
