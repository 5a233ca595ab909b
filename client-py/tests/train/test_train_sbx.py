"""The SBX family trains in ``wmr-train`` like SB3's: ``sac-jax`` and ``crossq`` train a few
thousand steps, save SB3-format zips with their records, and load in the benchmark by path
(the algorithm read from the zip) and as ``sbx-ALGO:PATH``."""

from __future__ import annotations

import contextlib
import io
import json
import os
from pathlib import Path

import numpy as np
import pytest

from wmr_gym import train
from wmr_gym.benchmark import cli as bench_cli
from wmr_gym.benchmark.policies import resolve
from wmr_gym.models import detect_algorithm
from wmr_gym.benchmark.records import read_csv
from wmr_gym.train import recipes

BACKEND = os.environ["WMR_TEST_BACKEND"]
#: Short episodes near the goal, small networks: a few thousand steps are many episodes.
TASK = ["--tau", "5", "--control-period", "0.1", "--start-half-width", "1.5"]


def _train(recipe: str, out: Path, *extra: str) -> str:
    printed = io.StringIO()
    args = ["--recipe", recipe, "--timesteps", "2000", *TASK, "--hyper", "learning_starts=500",
            "--eval-every", "1000", "--eval-episodes", "4", "--out", str(out), "--no-progress", "--no-benchmark",
            "--backend", BACKEND, *extra]
    with contextlib.redirect_stdout(printed):
        assert train.main(args) == 0
    return printed.getvalue()


@pytest.fixture(scope="module")
def sac_jax(tmp_path_factory: pytest.TempPathFactory) -> tuple[Path, str]:
    out = tmp_path_factory.mktemp("sac-jax")
    return out, _train("sac-jax", out, "--hyper", "policy_kwargs={'net_arch': [32, 32]}")


def test_the_sbx_recipes_ship_on_sbx_algorithms() -> None:
    assert recipes.load("sac-jax").algo == "sbx-sac" and recipes.load("crossq").algo == "sbx-crossq"
    sac, jax = recipes.load("sac"), recipes.load("sac-jax")
    assert jax.hyper == sac.hyper and jax.config == sac.config  # the same values on the other library
    assert recipes.load("crossq").hyper["policy_kwargs"]["net_arch"] == {"pi": [128, 128], "qf": [256, 256]}


def test_sac_jax_trains_saves_and_records(sac_jax: tuple[Path, str]) -> None:
    out, printed = sac_jax
    assert "trained SBX-SAC for 2000 timesteps" in printed
    assert detect_algorithm(out / "model.zip") == "sbx-sac" and detect_algorithm(out / "best_model.zip") == "sbx-sac"
    rec = json.loads((out / "model.json").read_text())
    assert rec["algo"] == "sbx-sac" and rec["recipe"] == "sac-jax" and rec["timesteps"] == 2000
    assert rec["normalize"] is None and not (out / "model.vecnormalize.pkl").exists()
    assert (out / "model_replay_buffer.pkl").exists()  # for --resume, as SB3's off-policy models
    evals = [line.split(",")[0] for line in (out / "evaluations.csv").read_text().splitlines()[1:]]
    assert evals == ["1000", "2000"]


def test_an_sbx_model_benchmarks_by_path_and_by_algo(sac_jax: tuple[Path, str], tmp_path: Path) -> None:
    model = sac_jax[0] / "model.zip"
    args = ["--suite", "random", "--episodes", "3", *TASK, "--policy", str(model), "--policy", f"sbx-sac:{model}",
            "--policy", "stc", "--out", str(tmp_path), "--backend", BACKEND, "--no-progress", "--no-plots"]
    assert bench_cli.main(args) == 0
    rows = read_csv(tmp_path / "episodes.csv")
    a = [r["final_centre_error_m"] for r in rows if r["policy"] == "model"]
    b = [r["final_centre_error_m"] for r in rows if r["policy"] == "model-2"]
    assert len(a) == 3 and a == b  # the same file, the same deterministic actions


def test_a_loaded_sbx_model_predicts_what_the_trained_one_did(sac_jax: tuple[Path, str]) -> None:
    from wmr_gym._sbx import import_sbx

    sbx = import_sbx("this test")
    out = sac_jax[0]
    policy = resolve(str(out / "model.zip"))
    obs = np.random.default_rng(0).normal(size=(5, *policy.predictor.observation_space.shape)).astype(np.float32)  # type: ignore[union-attr]
    again = sbx.SAC.load(str(out / "model.zip"), device="cpu", custom_objects={"buffer_size": 1})
    assert np.array_equal(policy.predictor.predict(obs, deterministic=True)[0], again.predict(obs, deterministic=True)[0])  # type: ignore[union-attr]
    assert not np.allclose(policy.predictor.predict(obs, deterministic=True)[0], 0.0)  # type: ignore[union-attr]


def test_crossq_trains_and_resumes(tmp_path: Path) -> None:
    first, second = tmp_path / "a", tmp_path / "b"
    _train("crossq", first, "--hyper", "policy_kwargs={'net_arch': {'pi': [32, 32], 'qf': [64, 64]}}")
    assert detect_algorithm(first / "model.zip") == "sbx-crossq"
    printed = io.StringIO()
    with contextlib.redirect_stdout(printed):
        code = train.main(["--resume", str(first / "model.zip"), "--timesteps", "400", "--eval-episodes", "2",
                           "--out", str(second), "--no-progress", "--no-benchmark", "--backend", BACKEND])
    assert code == 0
    assert "replay buffer of 2000 transitions" in printed.getvalue()
    rec = json.loads((second / "model.json").read_text())
    assert rec["timesteps"] == 2400 and rec["algo"] == "sbx-crossq"
