"""Tests that the benchmark's references are trustworthy: the pure-Python env is a valid
Gymnasium env that follows the task's physics (and, where ``wmr_gym`` imports, matches the
served task step for step), and the NumPy batch computes exactly what N copies of it compute.
No timing here: the benchmark is ``perf.py``.

Run: ``python -m pytest benchmarks/test_reference_env.py``.
"""

from __future__ import annotations

import math

import gymnasium as gym
import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env

import reference_env as ref
from numpy_vector_env import NumpyVectorEnv

N = 16
STEPS = ref.EPISODE_STEPS + 2  # a full episode, its terminal step and the autoreset step


def test_passes_gymnasium_check_env():
    check_env(ref.ReferenceEnv(), skip_render_check=True)


def test_builds_through_gym_make_and_make_vec():
    env = gym.make(ref.ENV_ID)
    obs, _ = env.reset(seed=3)
    assert obs.shape == (11,) and env.observation_space.contains(obs)
    venv = gym.make_vec(ref.ENV_ID, num_envs=4, vectorization_mode="vector_entry_point")
    assert isinstance(venv.unwrapped, NumpyVectorEnv)
    obs, _ = venv.reset(seed=3)
    assert obs.shape == (4, 11)


def test_arc_integration_is_exact_for_straight_lines_and_full_circles():
    x, y, th = ref.integrate_arc(1.0, 2.0, 0.3, 1.0, 0.0, 2.0)
    assert (x, y, th) == pytest.approx((1.0 + 2.0 * math.cos(0.3), 2.0 + 2.0 * math.sin(0.3), 0.3), abs=1e-12)
    x, y, th = 1.0, 2.0, 0.3
    w = 2.0 * math.pi / (100 * ref.DT)
    for _ in range(100):
        x, y, th = ref.integrate_arc(x, y, th, 0.7, w, ref.DT)
    assert (x, y) == pytest.approx((1.0, 2.0), abs=1e-9)


def test_arc_matches_fine_rk4():
    def rhs(s, v, w):
        return (v * math.cos(s[2]), v * math.sin(s[2]), w)

    s, h = (0.5, -1.0, 2.0), ref.DT / 200
    for _ in range(200):
        k1 = rhs(s, 0.8, 2.5)
        k2 = rhs([a + h / 2 * b for a, b in zip(s, k1)], 0.8, 2.5)
        k3 = rhs([a + h / 2 * b for a, b in zip(s, k2)], 0.8, 2.5)
        k4 = rhs([a + h * b for a, b in zip(s, k3)], 0.8, 2.5)
        s = tuple(a + h / 6 * (b + 2 * c + 2 * d + e) for a, b, c, d, e in zip(s, k1, k2, k3, k4))
    assert ref.integrate_arc(0.5, -1.0, 2.0, 0.8, 2.5, ref.DT) == pytest.approx(s, abs=1e-12)


def test_reference_runs_from_own_virtual_point_to_the_goals_and_rests_at_both_ends():
    start, goal = (3.0, 2.0, math.pi), (0.0, 0.0, 1.0)
    sign, cx, cy = ref.plan_quintic(*start, *goal)
    zx, zy, vx, vy = ref.reference_at(cx, cy, 0.0)
    assert (zx, zy) == pytest.approx((3.0 + sign * ref.L * math.cos(math.pi), 2.0 + sign * ref.L * math.sin(math.pi)))
    assert (vx, vy) == (0.0, 0.0)
    zx, zy, vx, vy = ref.reference_at(cx, cy, ref.TAU)
    assert (zx, zy) == pytest.approx((sign * ref.L * math.cos(1.0), sign * ref.L * math.sin(1.0)))
    assert (vx, vy) == (0.0, 0.0)


def test_observation_reports_goal_frame_pose_and_time_to_go():
    env = ref.ReferenceEnv()
    obs, _ = env.reset(seed=0, options={"start": (1.0, 0.0, 0.0), "goal": (0.0, 0.0, math.pi / 2), "disturbance": (0, 0)})
    # goal frame: x along the goal heading (+y world), so the start at world (1, 0) is at (0, -1)
    assert obs[:5] == pytest.approx([0.0, -1.0, 0.0, -1.0, 1.0], abs=1e-6)
    obs, reward, terminated, truncated, _ = env.step(np.array([1.0, 0.0], dtype=np.float32))
    assert obs[4] == pytest.approx(1.0 - 1.0 / ref.EPISODE_STEPS) and obs[5] == 1.0
    assert reward < 0 and not terminated and not truncated


def _scenarios(rng: np.random.Generator) -> dict[str, np.ndarray]:
    start = np.column_stack([rng.uniform(-5, 5, N), rng.uniform(-5, 5, N), rng.uniform(-math.pi, math.pi, N)])
    goal = np.column_stack([rng.uniform(-1, 1, N), rng.uniform(-1, 1, N), rng.uniform(0, 2 * math.pi, N)])
    return {"start": start, "goal": goal, "disturbance": rng.uniform(-0.15, 0.15, (N, 2))}


def _actions(rng: np.random.Generator, opts: dict[str, np.ndarray]) -> np.ndarray:
    """Random actions beyond the bounds (clipping); for envs 0-3 a turn rate that cancels the
    disturbance (the small-angle branch of the arc), and full speed ahead for envs 0-2 so that
    they drive straight out of the arena."""
    a = rng.uniform(-1.3, 1.3, (STEPS, N, 2)).astype(np.float32)
    a[:, :4, 1] = (-opts["disturbance"][:4, 1] / ref.W_MAX).astype(np.float32)
    a[:, :3, 0] = 1.0
    return a


def test_numpy_batch_agrees_with_n_pure_python_envs():
    rng = np.random.default_rng(7)
    opts = _scenarios(rng)
    actions = _actions(rng, opts)
    venv = NumpyVectorEnv(N)
    vobs, _ = venv.reset(seed=1, options=opts)
    envs = [ref.ReferenceEnv() for _ in range(N)]
    sobs = [e.reset(seed=1, options={k: v[i] for k, v in opts.items()})[0] for i, e in enumerate(envs)]
    np.testing.assert_allclose(vobs, np.stack(sobs), rtol=1e-6, atol=1e-6)
    done_at = [None] * N
    for j in range(STEPS):
        vobs, vrew, vterm, vtrunc, _ = venv.step(actions[j])
        assert not vtrunc.any()
        for i, env in enumerate(envs):
            if done_at[i] is None:
                obs, rew, term, _, _ = env.step(actions[j, i])
                np.testing.assert_allclose(vobs[i], obs, rtol=1e-6, atol=1e-6, err_msg=f"env {i} step {j}")
                assert vrew[i] == pytest.approx(rew, abs=1e-6) and vterm[i] == term, f"env {i} step {j}"
                if term:
                    done_at[i] = j
            elif done_at[i] == j - 1:  # the autoreset step: a fresh episode, reward 0
                assert vrew[i] == 0.0 and not vterm[i]
                assert vobs[i, 4] == 1.0 and vobs[i, 5] == 0.0 and vobs[i, 6] == 0.0
    assert all(d is not None for d in done_at)
    assert max(done_at[:3]) < ref.EPISODE_STEPS - 1, "envs 0-2 should have left the arena"
    assert done_at[4] == ref.EPISODE_STEPS - 1, "a random-action env should run to tau"


def test_agrees_with_the_served_task_in_process():
    """Same start, goal, disturbance and actions as wmr-gym's in-process backend: the pose part of
    the observation (entries 0-6), the reward and the termination match. The reference entries
    7-10 differ by design (a simpler planner, see reference_env.py). Skipped without wmr_gym."""
    wmr = pytest.importorskip("wmr_gym")
    core = wmr._core
    if not hasattr(core.Session, "local"):
        pytest.skip("this wmr_gym build has no in-process backend")
    import json

    rng = np.random.default_rng(11)
    for case in range(4):
        start_deg = [float(rng.uniform(-5, 5)), float(rng.uniform(-5, 5)), float(rng.uniform(-180, 180))]
        goal_deg = [0.0, 0.0, float(rng.uniform(0, 360))]
        d = [float(v) for v in rng.uniform(-0.15, 0.15, 2)]
        session = core.Session.local(1, "{}")
        opts = json.dumps({"start": start_deg, "goal": goal_deg, "disturbance": d})
        served, _ = session.reset(np.zeros(1, np.uint32), np.zeros(1, np.uint64), [opts])
        rad = lambda p: (p[0], p[1], math.radians(p[2]))  # noqa: E731
        env = ref.ReferenceEnv()
        obs, _ = env.reset(seed=0, options={"start": rad(start_deg), "goal": rad(goal_deg), "disturbance": d})
        np.testing.assert_allclose(served[0, :7], obs[:7], rtol=1e-6, atol=1e-6)
        acts = rng.uniform(-1.2, 1.2, (ref.EPISODE_STEPS, 2)).astype(np.float32)
        if case == 0:
            acts[:] = (1.0, -d[1] / ref.W_MAX)  # straight out of the arena
        for j, a in enumerate(acts):
            served, reward, term, trunc, _ = session.step(a[None], np.zeros(1, np.uint8))
            obs, r, t, _, _ = env.step(a)
            np.testing.assert_allclose(served[0, :7], obs[:7], rtol=1e-5, atol=1e-5, err_msg=f"case {case} step {j}")
            assert reward[0] == pytest.approx(r, rel=1e-5, abs=1e-6) and bool(term[0]) == t, f"case {case} step {j}"
            if t:
                break
        assert t, f"case {case} did not end"
        session.close()
