"""Lazy planning seen from Python: a config that reads no plan (``include_reference=False``, no
residual, no tracking reward) plans nothing unless asked, its plan-derived metrics and reset
info fields are None (not NaN), a baseline or a state read plans without changing the episode,
and the Gymnasium checks still pass."""

from __future__ import annotations

import math

import gymnasium as gym
import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env

import wmr_gym  # noqa: F401  (registers the ids)
from wmr_gym.baselines import PI
from wmr_gym.vector import PoseRegulationVectorEnv, final_metrics

CFG = {"tau": 3.0, "start_half_width": 1.0}
PLAN_METRICS = ("final_point_error_m", "tracking_mse_m2", "direction", "trajectory")


def _episode(env: gym.Env, seed: int, policy) -> tuple[dict, dict, list]:  # type: ignore[type-arg]
    """Runs one episode; returns the reset info, the final metrics and every step's
    (observation entries 0-8, reward)."""
    obs, info = env.reset(seed=seed)
    steps = [(obs[:9].tobytes(), None)]
    k = 0
    while True:
        obs, reward, term, trunc, step_info = env.step(policy(obs, k))
        steps.append((obs[:9].tobytes(), float(reward)))
        k += 1
        if term or trunc:
            return info, step_info["metrics"], steps


def _agent(obs, k):  # type: ignore[no-untyped-def]
    return np.array([math.sin(0.3 * k), 0.5], dtype=np.float32)


def test_no_plan_config_has_none_for_the_plan_metrics_and_the_same_episode(backend: str) -> None:
    lazy = gym.make("WMR/PoseRegulation-v0", backend=backend, include_reference=False, **CFG)
    full = gym.make("WMR/PoseRegulation-v0", backend=backend, **CFG)
    try:
        li, lm, ls = _episode(lazy, 3, _agent)
        fi, fm, fs = _episode(full, 3, _agent)
        assert li["direction"] is None and li["trajectory"] is None
        assert isinstance(fi["direction"], str) and isinstance(fi["trajectory"], str)
        assert {k: v for k, v in li.items() if k not in PLAN_METRICS} == {
            k: v for k, v in fi.items() if k not in PLAN_METRICS
        }
        for k in PLAN_METRICS:
            assert lm[k] is None, k
            assert fm[k] is not None, k
        assert {k: v for k, v in lm.items() if k not in PLAN_METRICS} == {
            k: v for k, v in fm.items() if k not in PLAN_METRICS
        }
        assert ls == fs, "same observations (entries 0-8) and rewards"
    finally:
        lazy.close()
        full.close()


@pytest.mark.parametrize("join", [0, 17])
def test_a_baseline_planning_late_gives_the_planned_episode(backend: str, join: int) -> None:
    lazy = gym.make("WMR/PoseRegulation-v0", backend=backend, include_reference=False, **CFG)
    full = gym.make("WMR/PoseRegulation-v0", backend=backend, **CFG)
    pi = PI()

    def policy(obs, k):  # type: ignore[no-untyped-def]
        return _agent(obs, k) if k < join else pi.predict(obs)[0]

    try:
        _, lm, ls = _episode(lazy, 5, policy)
        _, fm, fs = _episode(full, 5, policy)
        assert ls == fs
        expect = dict(fm)
        if join > 0:
            expect["tracking_mse_m2"] = None  # the error before the plan was never measured
        assert lm == expect
    finally:
        lazy.close()
        full.close()


def test_check_env_and_a_rendered_env_without_a_plan(backend: str) -> None:
    env = gym.make("WMR/PoseRegulation-v0", backend=backend, include_reference=False, **CFG).unwrapped
    try:
        check_env(env, skip_render_check=True)
    finally:
        env.close()
    pytest.importorskip("matplotlib")
    # a render mode reads the state after every reset and step: that plans at t = 0, so the
    # episode has every metric, those of the default config
    rendered = gym.make(
        "WMR/PoseRegulation-v0", backend=backend, render_mode="rgb_array", include_reference=False, **CFG
    )
    full = gym.make("WMR/PoseRegulation-v0", backend=backend, **CFG)
    try:
        _, rm, _ = _episode(rendered, 2, _agent)
        _, fm, _ = _episode(full, 2, _agent)
        assert rm == fm
        assert rendered.render().shape[2] == 3
    finally:
        rendered.close()
        full.close()


def test_vector_env_without_a_plan_reports_none(backend: str) -> None:
    venv = PoseRegulationVectorEnv(3, backend=backend, include_reference=False, **CFG)
    try:
        n = venv.task_spec["episode_steps"]
        for baseline in (False, True):
            _, infos = venv.reset(seed=1)
            assert all(d is None for d in infos["direction"]), infos["direction"]
            for k in range(n):
                a = PI().predict(np.zeros((3, 9)))[0] if baseline else np.tile(_agent(None, k), (3, 1))
                _, _, term, _, info = venv.step(a)
            assert term.all()
            for i in range(3):
                m = final_metrics(info, i)
                if baseline:  # planned at the first step: everything
                    assert isinstance(m["final_point_error_m"], float) and isinstance(m["tracking_mse_m2"], float)
                    assert isinstance(m["direction"], str)
                else:
                    assert all(m[k] is None for k in PLAN_METRICS), m
                    assert isinstance(m["final_centre_error_m"], float)
    finally:
        venv.close()


def test_the_benchmark_reports_every_metric_in_a_config_without_a_plan(backend: str, tmp_path) -> None:  # type: ignore[no-untyped-def]
    from wmr_gym.benchmark import records
    from wmr_gym.benchmark.policies import resolve
    from wmr_gym.benchmark.runner import EpisodeVectorEnv, run_policy
    from wmr_gym.benchmark.suites import build_suite

    suite = build_suite("random", episodes=3, seed=2, control_period=0.05, tau=2.0)
    cfgs = [{"include_reference": False}, {}]
    results = []
    for cfg in cfgs:
        venv = EpisodeVectorEnv(2, backend=backend, **cfg)
        try:
            results.append(run_policy(resolve("zero"), suite, venv, v_max=1.0, w_max=3.0))
        finally:
            venv.close()
    lazy, full = results
    for a, b in zip(lazy, full):
        assert a.metrics == b.metrics, "the benchmark plans every episode at t = 0: every metric"
        assert a.metrics["direction"] is not None
    # records tolerate an absent figure: None in the record, empty in the CSV, None read back
    m = dict(lazy[0].metrics, final_point_error_m=None, tracking_mse_m2=None)
    rec = records.make_record("s", "p", records.EpisodeResult(lazy[0].episode, lazy[0].reset_info, m), 5.0, 5.0)
    assert rec["final_point_error_m"] is None and rec["success_point"] is False
    path = tmp_path / "r.csv"
    records.write_csv(path, [rec])
    back = records.read_csv(path)[0]
    assert back["final_point_error_m"] is None and back["tracking_mse_m2"] is None
    assert back["final_centre_error_m"] == rec["final_centre_error_m"]
    s = records.summarise([rec])
    assert math.isnan(s["point_cm"]["mean"]) and s["centre_cm"]["mean"] == rec["final_centre_error_m"] * 100
