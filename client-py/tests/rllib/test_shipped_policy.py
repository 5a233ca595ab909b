"""The RLlib PPO policy shipped in ``wmr_gym/pretrained/rllib-ppo`` (``examples/rllib_ppo.py``
with its defaults) loads with the task config it trained in and still solves the task."""

from __future__ import annotations

import importlib.util
import json
from pathlib import Path

import wmr_gym.pretrained
from wmr_gym.benchmark import build_suite, resolve_all, run_benchmark
from wmr_gym.benchmark.policies import assign_control_periods

SHIPPED = Path(wmr_gym.pretrained.DIRECTORY) / "rllib-ppo"
EXAMPLE = Path(__file__).resolve().parents[3] / "examples" / "rllib_ppo.py"


def test_the_shipped_rllib_policy_was_trained_in_the_examples_task() -> None:
    spec = importlib.util.spec_from_file_location("rllib_ppo_example", EXAMPLE)
    assert spec is not None and spec.loader is not None
    example = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(example)
    record = json.loads((SHIPPED / "wmr-gym.json").read_text())
    assert record["algorithm"] == "PPO" and record["config"] == example.ENV_CONFIG


def test_the_shipped_rllib_policy_reaches_the_goal() -> None:
    policies = resolve_all([f"rllib:{SHIPPED}"], seed=3)
    assign_control_periods(policies, None)
    assert policies[0].control_period == 0.1
    suite = build_suite("random", episodes=8, seed=3, control_period=0.1)
    bench = run_benchmark([suite], policies, seed=3, progress=False)
    rows = bench.records_of("random", policies[0].name)
    assert len(rows) == 8
    assert sum(r["success"] for r in rows) >= 6, [round(r["final_centre_error_m"] * 100, 1) for r in rows]
