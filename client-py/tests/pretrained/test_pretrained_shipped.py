"""The models shipped in ``wmr_gym.pretrained`` load, match the env they were trained on (the
observation layout of today's task, their record's control period) and still solve it: a
change of the task that breaks them fails here, not in a user's first benchmark."""

from __future__ import annotations

import pytest

from wmr_gym import pretrained
from wmr_gym.benchmark.policies import assign_control_periods, resolve
from wmr_gym.benchmark.run import run_benchmark
from wmr_gym.benchmark.suites import build_suite
from wmr_gym.train import recipes

SHIPPED = pretrained.list()


def test_the_issue_models_are_shipped_with_their_records() -> None:
    assert {"sac", "sac-jax", "ppo", "residual-stc"} <= set(SHIPPED)
    for name in SHIPPED:
        r = pretrained.record(name)
        assert r["recipe"] == name and r["seed"] in (0, 5) and r["timesteps"] > 0 and r["wall_time_s"] > 0
        # trained at its recipe's control period (50 or 100 ms)
        assert r["config"]["control_period"] == recipes.load(name).config["control_period"] and r["evaluations"]


@pytest.mark.parametrize("name", SHIPPED)
def test_a_shipped_model_runs_in_the_benchmark(name: str, backend: str) -> None:
    p = resolve(f"pretrained:{name}", seed=3)
    assign_control_periods([p], None)
    assert p.control_period == pretrained.record(name)["config"]["control_period"]
    suite = build_suite("random", episodes=8, seed=3, control_period=0.05)
    bench = run_benchmark([suite], [p], seed=3, backend=backend, progress=False)
    rows = bench.records_of("random", p.name)
    assert len(rows) == 8 and all(r["steps"] == round(30.0 / p.control_period) for r in rows)  # tau 30 s at its period
    if name in ("sac", "sac-jax", "ppo", "residual-stc", "sac-her", "residual-noise"):
        assert sum(r["success"] for r in rows) >= 6, [round(r["final_centre_error_m"] * 100, 1) for r in rows]


def test_the_noise_model_is_precise_under_pose_noise(backend: str) -> None:
    """residual-noise on the noise suite at 1 cm / 1 deg, where PI and STC on the measured pose
    fall to about 60 % and 30 %."""
    p = resolve("pretrained:residual-noise", seed=3)
    assign_control_periods([p], None)
    suite = build_suite("noise", episodes=8, seed=17, control_period=0.05)
    bench = run_benchmark([suite], [p], seed=17, backend=backend, progress=False, tolerance_cm=1.0, tolerance_deg=1.0)
    rows = bench.records_of("noise", p.name)
    assert sum(r["success"] for r in rows) >= 7, [round(r["final_centre_error_m"] * 100, 2) for r in rows]
