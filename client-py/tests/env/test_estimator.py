"""The estimator through the wire: config entries, observation entries served from Rust, the
same episodes on both backends, and the benchmark's baselines on the estimate."""

from __future__ import annotations

import math

import gymnasium as gym
import numpy as np
import pytest

import wmr_gym
from wmr_gym.baselines import STC
from wmr_gym.benchmark.policies import resolve, with_estimator
from wmr_gym.benchmark.run import run_benchmark
from wmr_gym.benchmark.suites import build_suite
from wmr_gym.errors import WmrError

NOISE = {"position_std": 0.01, "heading_std": math.radians(1.0)}
CONFIG = {"estimator": "ekf", "observe_estimate": "beside", "noise": NOISE, "include_reference": False}


def _episode(backend: str, steps: int = 120) -> tuple[list[np.ndarray], list[float], dict]:
    env = gym.make("WMR/PoseRegulation-v0", backend=backend, **CONFIG)
    obs, _ = env.reset(seed=3)
    seen, rewards, info = [obs], [], {}
    for k in range(steps):
        action = STC().predict(obs)[0] if k % 3 else np.array([0.4, -0.2], dtype=np.float32)
        obs, r, term, trunc, info = env.step(action)
        seen.append(obs)
        rewards.append(float(r))
        assert not (term or trunc)
    env.close()
    return seen, rewards, info


def test_the_estimate_entries_are_served_in_the_spec_and_written_in_the_observation(backend: str) -> None:
    env = gym.make("WMR/PoseRegulation-v0", backend=backend, **CONFIG)
    names = [e["name"] for e in env.unwrapped.task_spec["observation"]]
    assert names[-6:] == ["est_x_goal", "est_y_goal", "est_cos_heading_error", "est_sin_heading_error", "d1_estimate", "d2_estimate"]
    assert env.observation_space.shape == (len(names),)
    obs, _ = env.reset(seed=1, options={"disturbance": [0.1, -0.1], "start": [2.0, 1.0, 30.0]})
    for _ in range(400):
        obs, *_ = env.step(STC().predict(obs)[0])
    assert env.observation_space.contains(obs)
    # the estimated d (normalised by v_max, w_max) has found the true one; the estimated pose
    # is far closer to the measured one's mean than one measurement's noise
    v_max, w_max = env.unwrapped.task_spec["config"]["v_max"], env.unwrapped.task_spec["config"]["w_max"]
    assert abs(obs[-2] * v_max - 0.1) < 0.02 and abs(obs[-1] * w_max + 0.1) < 0.02, obs[-2:]
    env.close()


def test_server_and_local_backends_give_the_same_episode() -> None:
    a_obs, a_r, a_info = _episode("server")
    b_obs, b_r, b_info = _episode("local")
    assert all(np.array_equal(x, y) for x, y in zip(a_obs, b_obs))
    assert a_r == b_r and a_info["applied_action"].tolist() == b_info["applied_action"].tolist()


@pytest.mark.parametrize(
    "config, needle",
    [
        ({"feedforward": True}, "'feedforward' needs an estimator"),
        ({"estimator": "ukf"}, "ukf"),
        ({"estimator": "ekf", "estimator_params": {"heading_std": -1.0}}, "estimator_params.heading_std"),
        ({"estimator": "ekf", "estimator_params": {"gain": 2.0}}, "gain"),
    ],
)
def test_bad_estimator_config_is_refused_by_name(backend: str, config: dict, needle: str) -> None:
    with pytest.raises(WmrError, match=needle.replace("(", r"\(")):
        gym.make("WMR/PoseRegulation-v0", backend=backend, **config)


def test_the_metrics_have_the_estimates_errors_only_with_an_estimator(backend: str) -> None:
    assert {"estimate_position_rms_m", "estimate_heading_rms_deg", "estimate_d1_rms", "estimate_d2_rms"} <= set(
        wmr_gym.METRIC_NAMES
    )
    for config, present in [({}, False), ({"estimator": "ekf"}, True)]:
        env = gym.make("WMR/PoseRegulation-v0", backend=backend, noise=NOISE, tau=2.0, **config)
        obs, _ = env.reset(seed=0)
        done = False
        while not done:
            obs, _, done, _, info = env.step(STC().predict(obs)[0])
        m = info["metrics"]
        assert (m["estimate_position_rms_m"] is not None) == present
        if present:
            assert 0 < m["estimate_position_rms_m"] < 0.01 and 0 < m["estimate_heading_rms_deg"] < 1.0
        env.close()


def test_baseline_names_take_an_estimator_and_feed_forward() -> None:
    p = resolve("stc+ekf+ff")
    assert p.kind == "baseline" and p.config == {"estimator": "ekf", "feedforward": True}
    assert p.session_config({"tau": 30.0}) == {"tau": 30.0, "estimator": "ekf", "feedforward": True}
    assert resolve("pi").config == {}
    for bad in ("pi+ff", "stc+ekf+ekf", "pi+kalman"):
        with pytest.raises(ValueError, match="modifier"):
            resolve(bad)
    assert with_estimator(["pi", "stc", "zero"], "ekf") == ["pi", "pi+ekf", "pi+ekf+ff", "stc", "stc+ekf", "stc+ekf+ff", "zero"]


def test_the_benchmark_puts_stc_on_the_estimate_beside_stc_under_noise(backend: str) -> None:
    suite = build_suite("noise", episodes=6, seed=99, control_period=0.05)
    policies = [resolve(n) for n in ("stc", "stc+ekf")]
    bench = run_benchmark([suite], policies, tolerance_cm=1.0, tolerance_deg=1.0, backend=backend, progress=False)
    plain, ekf = (bench.records_of("noise", n) for n in ("stc", "stc+ekf"))
    assert [r["seed"] for r in plain] == [r["seed"] for r in ekf]  # the same episodes
    assert all(r["estimate_position_rms_m"] is None for r in plain)
    assert all(r["estimate_position_rms_m"] is not None for r in ekf)
    # on the estimate the super-twisting term no longer chatters on the noise
    assert sum(r["control_effort"] for r in ekf) < 0.5 * sum(r["control_effort"] for r in plain)
    assert sum(r["success"] for r in ekf) >= sum(r["success"] for r in plain)
