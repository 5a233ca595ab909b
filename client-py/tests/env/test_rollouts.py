"""Determinism, observations inside the declared space, and the physics against a NumPy
reference of eq. (1) integrated exactly (circular arcs under a zero-order hold)."""

from __future__ import annotations

import numpy as np
import wmr_gym


def _rollout(env: wmr_gym.PoseRegulationEnv, seed: int, n: int) -> tuple[np.ndarray, np.ndarray]:
    obs, _ = env.reset(seed=seed)
    rng = np.random.default_rng(123)
    o, r = [obs], []
    for _ in range(n):
        obs, rew, term, trunc, _ = env.step(rng.uniform(-1, 1, 2).astype(np.float32))
        o.append(obs)
        r.append(rew)
        if term or trunc:
            break
    return np.array(o), np.array(r)


def test_same_seed_identical_other_seed_different(backend: str) -> None:
    env = wmr_gym.PoseRegulationEnv(backend=backend)
    try:
        a, ra = _rollout(env, 7, 200)
        b, rb = _rollout(env, 7, 200)
        c, _ = _rollout(env, 8, 200)
        assert np.array_equal(a, b) and np.array_equal(ra, rb)
        assert a.shape != c.shape or not np.array_equal(a, c)
    finally:
        env.close()


def test_observations_stay_in_space(backend: str) -> None:
    env = wmr_gym.PoseRegulationEnv(backend=backend, start_half_width=12.0)
    try:
        steps = 0
        for ep in range(6):
            obs, _ = env.reset(seed=ep)
            assert env.observation_space.contains(obs)
            done = False
            while not done:
                obs, rew, term, trunc, _ = env.step(env.action_space.sample())
                assert env.observation_space.contains(obs), obs
                assert isinstance(rew, float) and np.isfinite(rew)
                assert type(term) is bool and type(trunc) is bool
                done = term or trunc
                steps += 1
        assert steps > 2000
    finally:
        env.close()


def _arc(pose: np.ndarray, v: float, w: float, dt: float) -> np.ndarray:
    """Exact solution of (1) over dt with (v, w) held: a circular arc (or a segment)."""
    x, y, th = pose
    dth = w * dt
    half = 0.5 * dth
    sinc = 1.0 - half * half / 6.0 if abs(half) < 1e-4 else np.sin(half) / half
    dist = v * dt * sinc
    return np.array([x + dist * np.cos(th + half), y + dist * np.sin(th + half), th + dth])


def test_numpy_reference_of_eq1_agrees(backend: str) -> None:
    v_max, w_max, d = 1.0, 3.0, (0.1, -0.1)
    env = wmr_gym.PoseRegulationEnv(backend=backend, v_max=v_max, w_max=w_max)
    try:
        env.reset(seed=3, options={"start": [1.0, -2.0, 30.0], "goal": [0.0, 0.0, 90.0],
                                   "disturbance": list(d)})
        s = env.state()
        pose = np.array([s["x"], s["y"], s["theta"]])
        assert np.allclose(pose, [1.0, -2.0, np.radians(30.0)], atol=0, rtol=0)
        dt = env.task_spec["control_period"]
        rng = np.random.default_rng(0)
        worst = 0.0
        for _ in range(400):
            a = rng.uniform(-1.2, 1.2, 2).astype(np.float32)  # past the bounds: clipped
            _, _, term, _, info = env.step(a)
            v = float(np.clip(np.float64(a[0]), -1, 1)) * v_max
            w = float(np.clip(np.float64(a[1]), -1, 1)) * w_max
            pose = _arc(pose, v + d[0], w + d[1], dt)
            s = env.state()
            worst = max(worst, float(np.max(np.abs(pose - [s["x"], s["y"], s["theta"]]))))
            assert np.allclose(info["applied_action"], np.clip(a, -1, 1), atol=1e-7)
            if term:
                break
        assert worst < 1e-9, worst
    finally:
        env.close()
