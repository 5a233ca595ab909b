"""``wmr_gym.train`` trains a tiny model, saves it with its record, and benchmarks it beside PI
and STC; saved models load in the benchmark by path (algorithm read from the zip) or ALGO:PATH."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest
import torch

from wmr_gym.benchmark import cli as bench_cli
from wmr_gym.benchmark.policies import resolve
from wmr_gym.models import detect_algorithm
from wmr_gym.benchmark.records import read_csv
from wmr_gym import train

torch.set_num_threads(1)
#: Short episodes near the goal, so a few thousand steps are many episodes.
TASK = ["--tau", "5", "--control-period", "0.1", "--start-half-width", "1.5"]


@pytest.fixture(scope="module")
def trained(tmp_path_factory: pytest.TempPathFactory) -> tuple[Path, str]:
    """A SAC model trained for 3000 steps (module-wide) and what the training printed."""
    import contextlib
    import io
    import os

    out = tmp_path_factory.mktemp("train")
    printed = io.StringIO()
    args = ["--algo", "sac", "--timesteps", "3000", "--num-envs", "4", *TASK,
            "--hyper", "learning_starts=500", "--hyper", "policy_kwargs={'net_arch': [64, 64]}",
            "--eval-every", "1000", "--eval-episodes", "4", "--benchmark-episodes", "4",
            "--out", str(out), "--no-progress", "--no-plots",
            "--backend", os.environ["WMR_TEST_BACKEND"]]
    with contextlib.redirect_stdout(printed):
        assert train.main(args) == 0
    return out, printed.getvalue()


def test_training_saves_model_record_and_evaluations(trained: tuple[Path, str]) -> None:
    out, printed = trained
    assert (out / "model.zip").stat().st_size > 10_000 and (out / "best_model.zip").exists()
    record = json.loads((out / "model.json").read_text())
    assert record["algo"] == "sac" and record["timesteps"] == 3000
    assert record["config"]["control_period"] == 0.1
    evals = (out / "evaluations.csv").read_text().splitlines()
    assert evals[0].startswith("timesteps,") and [line.split(",")[0] for line in evals[1:]] == ["1000", "2000", "3000"]
    assert "trained SAC for 3000 timesteps" in printed


def test_training_ends_with_the_table_beside_pi_and_stc(trained: tuple[Path, str]) -> None:
    out, printed = trained
    names = [line.split()[0] for line in printed.splitlines() if line.split()[2:4] and "mean" in line.split()]
    assert names == ["sac-final", "sac-best", "pi", "stc"]
    rows = read_csv(out / "benchmark" / "episodes.csv")
    assert {r["policy"] for r in rows} == {"sac-final", "sac-best", "pi", "stc"}
    assert all(r["control_period_s"] == 0.1 and r["tau_s"] == 5.0 for r in rows)


def test_saved_model_benchmarks_by_path_and_by_algo(trained: tuple[Path, str], tmp_path: Path, backend: str) -> None:
    model = trained[0] / "model.zip"
    assert detect_algorithm(model) == "sac"
    args = ["--suite", "random", "--episodes", "3", *TASK, "--policy", str(model), "--policy", f"sac:{model}",
            "--policy", "pi", "--policy", "stc", "--out", str(tmp_path), "--backend", backend, "--no-progress"]
    assert bench_cli.main(args) == 0
    rows = read_csv(tmp_path / "episodes.csv")
    assert {r["policy"] for r in rows} == {"model", "model-2", "pi", "stc"}
    a = [r["final_centre_error_m"] for r in rows if r["policy"] == "model"]
    b = [r["final_centre_error_m"] for r in rows if r["policy"] == "model-2"]
    assert a == b  # the same file, the same deterministic actions
    assert (tmp_path / "plots" / "summary-random.png").exists()
    assert (tmp_path / "plots" / "paths-random-model.png").exists()


def test_ppo_is_detected_and_junk_is_refused(tmp_path: Path, backend: str) -> None:
    from stable_baselines3 import PPO

    from wmr_gym.sb3 import SB3VecEnv

    env = SB3VecEnv(1, backend=backend, tau=2.0, control_period=0.1)
    try:
        PPO("MlpPolicy", env, n_steps=64, batch_size=64, device="cpu").save(str(tmp_path / "ppo"))
    finally:
        env.close()
    assert detect_algorithm(tmp_path / "ppo.zip") == "ppo"
    assert resolve(str(tmp_path / "ppo")).kind == "ppo"  # ".zip" may be left out
    (tmp_path / "junk.zip").write_bytes(b"not a zip")
    with pytest.raises(ValueError, match="ALGO:PATH"):
        detect_algorithm(tmp_path / "junk.zip")


def test_a_model_for_other_observations_is_refused(tmp_path: Path, backend: str, capsys: pytest.CaptureFixture[str]) -> None:
    from stable_baselines3 import PPO

    from wmr_gym.sb3 import SB3VecEnv

    env = SB3VecEnv(1, backend=backend, tau=2.0, control_period=0.1, include_reference=False)
    try:
        PPO("MlpPolicy", env, n_steps=64, batch_size=64, device="cpu").save(str(tmp_path / "small"))
    finally:
        env.close()
    args = ["--suite", "random", "--episodes", "1", "--policy", str(tmp_path / "small.zip"), "--tau", "2",
            "--control-period", "0.1", "--backend", backend, "--out", str(tmp_path / "o"), "--no-progress"]
    assert bench_cli.main(args) == 1
    assert "shape (9,)" in capsys.readouterr().err  # the 9 entries without the reference


def test_a_few_thousand_steps_of_the_recipe_beat_random_actions_on_return(trained: tuple[Path, str], backend: str) -> None:
    """The learning smoke test: 3000 steps of the ``sac`` recipe (seeded) earn a higher mean
    return than random actions on the same 16 episodes (a different seed from training)."""
    from wmr_gym.benchmark.run import run_benchmark
    from wmr_gym.benchmark.suites import build_suite

    out, _ = trained
    suite = build_suite("random-constant", episodes=16, seed=7, tau=5.0, control_period=0.1, start_half_width=1.5)
    policies = [resolve(str(out / "model.zip"), seed=7), resolve("random", seed=7)]
    bench = run_benchmark([suite], policies, seed=7, backend=backend, progress=False)
    model, rnd = (np.mean([r["return"] for r in bench.records_of(suite.name, p.name)]) for p in policies)
    assert model > rnd + 1.0, (model, rnd)
