"""Tests that the benchmark's references are trustworthy: the pure-Python env is a valid
Gymnasium env that follows the task's physics (and, where ``wmr_gym`` imports, matches the
served task step for step), and the NumPy batch computes exactly what N copies of it compute.
No timing here: the benchmark is ``perf.py``.

Run: ``python -m pytest perf/test_reference_env.py``.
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
#: The server computes the reward in f32 (``reward.rs``), the references in f64: the shaping term
#: is W_SHAPING = 10 times a difference of two potentials of up to ~10 m, each a few f32 roundings
#: (relative 6e-8) away, so the rewards agree to a few 1e-5, not to 1e-6.
SERVED_REWARD_ATOL = 1e-4


def test_passes_gymnasium_check_env():
    check_env(ref.ReferenceEnv(), skip_render_check=True)


def test_builds_through_gym_make_and_make_vec():
    env = gym.make(ref.ENV_ID)
    obs, _ = env.reset(seed=3)
    assert obs.shape == (ref.OBS_DIM,) == (13,) and env.observation_space.contains(obs)
    venv = gym.make_vec(ref.ENV_ID, num_envs=4, vectorization_mode="vector_entry_point")
    assert isinstance(venv.unwrapped, NumpyVectorEnv)
    obs, _ = venv.reset(seed=3)
    assert obs.shape == (4, ref.OBS_DIM)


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
    assert obs[ref.V_MEASURED] == 0.0 and obs[ref.W_MEASURED] == 0.0, "odometry is 0 at reset"
    obs, reward, terminated, truncated, info = env.step(np.array([1.0, 0.0], dtype=np.float32))
    assert obs[4] == pytest.approx(1.0 - 1.0 / ref.EPISODE_STEPS) and obs[5] == 1.0
    assert obs[ref.V_MEASURED] == pytest.approx(1.0) and obs[ref.W_MEASURED] == pytest.approx(0.0, abs=1e-9)
    # 5 cm further from the goal, heading unchanged: shaping -10 * 0.05, effort -0.01 * 1
    assert reward == pytest.approx(-ref.W_SHAPING * ref.V_MAX * ref.DT - ref.W_EFFORT, abs=1e-9)
    assert not terminated and not truncated and info == {"is_success": False}


def test_odometry_shows_the_constant_disturbance():
    env = ref.ReferenceEnv()
    d = (0.07, -0.12)
    env.reset(seed=5, options={"disturbance": d})
    for k in range(40):
        obs, *_ = env.step(np.array([math.sin(0.2 * k), math.cos(0.13 * k)], dtype=np.float32))
        dv = (obs[ref.V_MEASURED] - obs[5]) * ref.V_MAX
        dw = (obs[ref.W_MEASURED] - obs[6]) * ref.W_MAX
        assert (dv, dw) == pytest.approx(d, abs=1e-6), f"step {k}"


def test_odometry_inverts_the_arc():
    for v, w in ((0.8, 2.5), (-0.3, 1e-5), (1.2, -4.0)):
        pose = ref.integrate_arc(0.5, -1.0, 2.0, v, w, ref.DT)
        assert ref.odometry(0.5, -1.0, 2.0, *pose, ref.DT) == pytest.approx((v, w), abs=1e-12)


def test_success_bonus_is_paid_per_step_within_tolerance():
    env = ref.ReferenceEnv()
    tol = math.radians(ref.SUCCESS_HEADING_DEG)
    for start, inside in (((0.03, -0.03, 0.9 * tol), True), ((0.04, 0.04, 0.0), False), ((0.0, 0.0, 1.1 * tol), False)):
        env.reset(seed=0, options={"start": start, "goal": (0.0, 0.0, 0.0), "disturbance": (0.0, 0.0)})
        _, reward, _, _, info = env.step(np.zeros(2, dtype=np.float32))
        assert info["is_success"] is inside, start
        assert reward == pytest.approx(ref.W_SUCCESS if inside else 0.0, abs=1e-12), start


def test_the_shaping_sums_to_the_pose_error_removed():
    env = ref.ReferenceEnv()
    obs, _ = env.reset(seed=9, options={"disturbance": (0.0, 0.0)})
    phi0 = ref.potential(*(float(v) for v in obs[:4]))
    total, a = 0.0, np.array([0.6, 0.2], dtype=np.float32)
    while True:
        obs, reward, terminated, _, info = env.step(a)
        total += reward - (ref.W_SUCCESS if info["is_success"] else 0.0) + ref.W_EFFORT * float(a @ a)
        if terminated:
            break
    phi = ref.potential(*(float(v) for v in obs[:4]))
    assert total == pytest.approx(ref.W_SHAPING * (phi - phi0) - (ref.W_EXIT if env._k < ref.EPISODE_STEPS else 0.0), abs=1e-5)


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
        vobs, vrew, vterm, vtrunc, vinfo = venv.step(actions[j])
        assert not vtrunc.any() and vinfo["_is_success"].all()
        for i, env in enumerate(envs):
            if done_at[i] is None:
                obs, rew, term, _, info = env.step(actions[j, i])
                np.testing.assert_allclose(vobs[i], obs, rtol=1e-6, atol=1e-6, err_msg=f"env {i} step {j}")
                assert vrew[i] == pytest.approx(rew, abs=1e-6) and vterm[i] == term, f"env {i} step {j}"
                assert vinfo["is_success"][i] == info["is_success"], f"env {i} step {j}"
                if term:
                    done_at[i] = j
            elif done_at[i] == j - 1:  # the autoreset step: a fresh episode, reward 0
                assert vrew[i] == 0.0 and not vterm[i] and not vinfo["is_success"][i]
                assert vobs[i, 4] == 1.0 and not vobs[i, 5 : ref.BASE_LEN].any()
    assert all(d is not None for d in done_at)
    assert max(done_at[:3]) < ref.EPISODE_STEPS - 1, "envs 0-2 should have left the arena"
    assert done_at[4] == ref.EPISODE_STEPS - 1, "a random-action env should run to tau"


def test_numpy_batch_without_reference_entries_is_the_first_entries():
    rng = np.random.default_rng(8)
    opts = _scenarios(rng)
    actions = _actions(rng, opts)
    full, short = NumpyVectorEnv(N), NumpyVectorEnv(N, include_reference=False)
    assert short.single_observation_space.shape == (ref.BASE_LEN,)
    a, _ = full.reset(seed=2, options=opts)
    b, _ = short.reset(seed=2, options=opts)
    np.testing.assert_array_equal(a[:, : ref.BASE_LEN], b)
    for j in range(40):
        fa, ra, ta, _, _ = full.step(actions[j])
        fb, rb, tb, _, _ = short.step(actions[j])
        np.testing.assert_array_equal(fa[:, : ref.BASE_LEN], fb)
        np.testing.assert_array_equal(ra, rb)
        np.testing.assert_array_equal(ta, tb)
        assert short.observation_space.contains(fb)


def _local_core():
    """``wmr_gym._core`` with the in-process backend, or skip."""
    wmr = pytest.importorskip("wmr_gym")
    core = wmr._core
    if not hasattr(core.Session, "local"):
        pytest.skip("this wmr_gym build has no in-process backend")
    return core


def test_constants_and_spaces_are_the_served_tasks():
    """Observation names and bounds, physics, reward weights and success tolerance as the served
    task's spec states them (its defaults). Skipped without wmr_gym."""
    session = _local_core().Session.local(1, {})
    spec = session.spec
    session.close()
    low, high = ref.observation_bounds()
    assert [e["name"] for e in spec["observation"]] == list(ref.OBS_NAMES)
    assert [e["low"] for e in spec["observation"]] == low.tolist()
    assert [e["high"] for e in spec["observation"]] == high.tolist()
    cfg = spec["config"]
    assert (cfg["tau"], cfg["control_period"], cfg["l"], cfg["v_max"], cfg["w_max"]) == (ref.TAU, ref.DT, ref.L, ref.V_MAX, ref.W_MAX)
    assert (cfg["start_half_width"], cfg["goal_half_width"], cfg["arena_radius"]) == (ref.START_HALF_WIDTH, 0.0, ref.ARENA_RADIUS)
    assert cfg["noise"] == {"position_std": 0.0, "heading_std": 0.0} and cfg["residual"] is None
    b = ref.DISTURBANCE_BOUND
    assert cfg["disturbance"] == {"kind": "random_constant", "low": [-b, -b], "high": [b, b]}
    w = cfg["reward"]
    assert w["form"] == "shaped"
    assert (w["shaping"], w["heading"], w["gamma"], w["success"], w["effort"], w["exit"]) == (
        ref.W_SHAPING, ref.W_HEADING, ref.GAMMA, ref.W_SUCCESS, ref.W_EFFORT, ref.W_EXIT)
    assert cfg["success"] == {"position_m": ref.SUCCESS_POSITION_M, "heading_deg": ref.SUCCESS_HEADING_DEG}
    assert np.float32(spec["success_heading_distance"]) == np.float32(ref.SUCCESS_HEADING_DISTANCE)


def test_agrees_with_the_served_task_in_process():
    """Same start, goal, disturbance and actions as wmr-gym's in-process backend: the observation
    but the reference (entries 0-8: pose, time to go, applied command, odometry), the reward (to
    f32 rounding), ``is_success`` and the termination match. The reference entries 9-12 differ by
    design (a simpler planner, see reference_env.py). Case 0 drives out of the arena, case 1 rests
    at the goal (the success bonus). Skipped without wmr_gym."""
    core = _local_core()
    n = ref.BASE_LEN
    rng = np.random.default_rng(11)
    for case in range(5):
        start_deg = [float(rng.uniform(-5, 5)), float(rng.uniform(-5, 5)), float(rng.uniform(-180, 180))]
        goal_deg = [0.0, 0.0, float(rng.uniform(0, 360))]
        d = [float(v) for v in rng.uniform(-0.15, 0.15, 2)]
        if case == 1:
            start_deg, d = [0.01, -0.02, goal_deg[2] + 2.0], [0.0, 0.0]
        session = core.Session.local(1, {})
        opts = {"start": start_deg, "goal": goal_deg, "disturbance": d}
        served, _ = session.reset(np.zeros(1, np.uint32), np.zeros(1, np.uint64), [opts])
        rad = lambda p: (p[0], p[1], math.radians(p[2]))  # noqa: E731
        env = ref.ReferenceEnv()
        obs, _ = env.reset(seed=0, options={"start": rad(start_deg), "goal": rad(goal_deg), "disturbance": d})
        assert served.shape == (1, ref.OBS_DIM)
        np.testing.assert_allclose(served[0, :n], obs[:n], rtol=1e-6, atol=1e-6)
        acts = rng.uniform(-1.2, 1.2, (ref.EPISODE_STEPS, 2)).astype(np.float32)
        if case == 0:
            acts[:] = (1.0, -d[1] / ref.W_MAX)  # straight out of the arena
        if case == 1:
            acts[:] = 0.0  # stays within the tolerance: reward W_SUCCESS every step
        successes = 0
        for j, a in enumerate(acts):
            out = session.step(a[None], np.zeros(1, np.uint8))
            assert len(out) == 6, "obs, reward, terminated, truncated, applied, success"
            served, reward, term, trunc, applied, success = out
            obs, r, t, _, info = env.step(a)
            msg = f"case {case} step {j}"
            np.testing.assert_allclose(served[0, :n], obs[:n], rtol=1e-5, atol=1e-5, err_msg=msg)
            np.testing.assert_array_equal(applied[0], obs[5:7], err_msg=msg)
            assert reward.dtype == np.float32 and reward[0] == pytest.approx(r, rel=1e-5, abs=SERVED_REWARD_ATOL), msg
            assert bool(term[0]) == t and not trunc[0] and bool(success[0]) == info["is_success"], msg
            successes += info["is_success"]
            if t:
                break
        assert t, f"case {case} did not end"
        if case == 0:
            assert j < ref.EPISODE_STEPS - 1 and r < -ref.W_EXIT / 2, "case 0 leaves the arena (exit penalty)"
        if case == 1:
            assert successes == ref.EPISODE_STEPS
        session.close()
