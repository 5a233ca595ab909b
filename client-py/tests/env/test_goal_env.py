"""The goal env's ``compute_reward`` is the served reward, bit for bit, for its own goal and for
relabelled ones (HER), from goals alone; ``compute_terminated`` / ``compute_truncated`` agree
with the episode's end."""

from __future__ import annotations

import numpy as np
import pytest

from wmr_gym.goal import ORIGIN, GoalPoseRegulationEnv


def _episode(env: GoalPoseRegulationEnv, seed: int) -> list[tuple]:
    rng = np.random.default_rng(seed)
    d, _ = env.reset(seed=seed)
    out = []
    while True:
        a = rng.uniform(-1, 1, 2).astype(np.float32)
        d, r, term, trunc, info = env.step(a)
        out.append((d, r, term, trunc, info))
        if term or trunc:
            return out


def test_compute_reward_equals_the_served_reward_exactly(backend: str) -> None:
    env = GoalPoseRegulationEnv(backend=backend, tau=6.0, start_half_width=0.3)
    try:
        steps = _episode(env, 3) + _episode(env, 4)
        served = np.array([s[1] for s in steps], dtype=np.float32)
        assert np.unique(served).size > 10
        for d, r, _, _, info in steps:
            assert env.compute_reward(d["achieved_goal"], d["desired_goal"], info) == np.float32(r)
            assert env.compute_reward(d["achieved_goal"], d["desired_goal"], None) == np.float32(r)
        ag = np.stack([s[0]["achieved_goal"] for s in steps])
        dg = np.stack([s[0]["desired_goal"] for s in steps])
        infos = np.array([s[4] for s in steps], dtype=object)
        batch = env.compute_reward(ag, dg, infos)
        assert batch.dtype == np.float32 and batch.shape == served.shape
        assert np.array_equal(batch, served), np.flatnonzero(batch != served)[:5]
        # relabelled with the pose reached: zero distance and the success bonus
        relabel = env.compute_reward(ag, ag, infos)
        assert np.all(relabel == np.float32(1.0))
        assert np.all(dg == ORIGIN)
        term = env.compute_terminated(ag, dg, infos)
        assert term.tolist() == [s[2] for s in steps]
        assert not env.compute_truncated(ag, dg, infos).any()
        assert env.compute_terminated(ag[-1], dg[-1], steps[-1][4]) is True
    finally:
        env.close()


def test_weights_and_tolerance_come_from_the_served_config(backend: str) -> None:
    env = GoalPoseRegulationEnv(
        backend=backend, tau=4.0, control_period=0.1,
        reward={"distance": 2.0, "heading": 0.5, "success": 3.0}, success={"position_m": 0.2},
    )
    try:
        cfg = env.env.task_spec["config"]
        assert cfg["reward"]["form"] == "goal" and cfg["reward"]["effort"] == 0.01  # resolved defaults
        far = np.array([3.0, 4.0, 0.0, 1.0], np.float32)  # 5 m and 90 deg off
        assert env.compute_reward(far, ORIGIN, {}) == pytest.approx(-2.0 * (5.0 + 0.5 * np.sqrt(2.0)))
        near = np.array([0.1, 0.0, 1.0, 0.0], dtype=np.float32)
        assert env.compute_reward(near, ORIGIN, {}) == pytest.approx(-2.0 * 0.1 + 3.0)
    finally:
        env.close()
    with pytest.raises(ValueError, match="reward form 'goal'"):
        GoalPoseRegulationEnv(backend=backend, reward={"form": "shaped"})
