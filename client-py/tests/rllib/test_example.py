"""examples/rllib_ppo.py end to end (its --quick smoke run): PPO trains, the policy is saved
with its task config, and the package's benchmark runs it beside PI and STC; the saved
policy then runs from ``wmr-benchmark --policy rllib:DIR`` too."""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

import wmr_gym.rllib
from wmr_gym.benchmark import cli

ROOT = Path(__file__).resolve().parents[3]
EXAMPLE = ROOT / "examples" / "rllib_ppo.py"


@pytest.fixture(scope="module")
def trained(tmp_path_factory: pytest.TempPathFactory) -> tuple[Path, str]:
    """The output folder and stdout of one quick run of the example."""
    out = tmp_path_factory.mktemp("rllib-ppo")
    env = {**os.environ, "RAY_USAGE_STATS_ENABLED": "0"}
    run = subprocess.run(
        [sys.executable, str(EXAMPLE), "--quick", "--out", str(out)],
        capture_output=True, text=True, timeout=600, env=env,
    )
    assert run.returncode == 0, run.stderr[-4000:]
    return out, run.stdout


def test_the_example_trains_saves_and_benchmarks_beside_pi_and_stc(trained: tuple[Path, str]) -> None:
    out, stdout = trained
    assert "iteration 2: 1024 env steps" in stdout
    record = json.loads((out / "policy" / "wmr-gym.json").read_text())
    assert record["algorithm"] == "PPO" and record["config"]["control_period"] == 0.1 and record["config"]["include_body_goal"]
    table = (out / "benchmark" / "table.txt").read_text()
    for name in ("rllib-policy", "pi", "stc"):
        assert f"\n{name} " in table, name
    episodes = json.loads((out / "benchmark" / "episodes.json").read_text())
    rows = episodes["episodes"] if isinstance(episodes, dict) and "episodes" in episodes else episodes
    assert len([r for r in rows if r["policy"] == "rllib-policy"]) == 8


def test_the_saved_policy_acts_as_the_trained_module(trained: tuple[Path, str]) -> None:
    out, _ = trained
    policy, record = wmr_gym.rllib.load_policy(out / "policy")
    obs = np.random.default_rng(0).uniform(-1, 1, (16, policy.observation_space.shape[0]))
    a, _ = policy.predict(obs.astype(np.float32))
    b, _ = policy.predict(obs.astype(np.float32))
    one, _ = policy.predict(obs[0].astype(np.float32))
    assert a.shape == (16, 2) and a.dtype == np.float32 and np.all(np.abs(a) <= 1)
    np.testing.assert_array_equal(a, b)  # deterministic: the distribution's mean
    np.testing.assert_allclose(one, a[0], rtol=1e-6, atol=1e-7)
    assert len({tuple(r) for r in a.round(6)}) > 1  # it looks at the observation
    sampled, _ = policy.predict(obs.astype(np.float32), deterministic=False)
    assert not np.array_equal(sampled, a)


def test_wmr_benchmark_runs_an_rllib_policy(trained: tuple[Path, str], tmp_path: Path) -> None:
    out, _ = trained
    code = cli.main([
        "--suite", "random", "--episodes", "2", "--policy", f"rllib:{out / 'policy'}",
        "--policy", "pi", "--no-plots", "--no-progress", "--out", str(tmp_path),
    ])
    assert code == 0
    assert "rllib-policy" in (tmp_path / "table.txt").read_text()


def test_an_rllib_policy_path_without_a_policy_is_refused(tmp_path: Path) -> None:
    with pytest.raises(ValueError, match="not a policy saved by wmr_gym.rllib.save_policy"):
        wmr_gym.rllib.load_policy(tmp_path)
