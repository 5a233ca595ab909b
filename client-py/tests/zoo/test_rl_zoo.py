"""RL Baselines3 Zoo, first class: the shipped hyperparameter files are keyed by the training ids
and train through ``rl_zoo3.train``; ``wmr-benchmark`` runs the run folder with the run's
statistics and task config (its ``env_kwargs``: control period, tau), the baselines beside it
at the same period; a run that normalised and lost its statistics is refused."""

from __future__ import annotations

import contextlib
import io
import os
import subprocess
import sys
from pathlib import Path

import gymnasium as gym
import numpy as np
import pytest
import yaml

import wmr_gym
from wmr_gym import zoo
from wmr_gym.benchmark import cli as bench_cli
from wmr_gym.benchmark.policies import resolve
from wmr_gym.benchmark.records import read_csv
from wmr_gym.variants import VARIANTS

#: The ids a zoo file has an entry for: every flat training id (not the eight fixed paper cases).
FLAT_IDS = {wmr_gym.ENV_ID, *(v.env_id for v in VARIANTS)}
RUN_ENV = "WMR-PoseRegulation-v0"  # the zoo's folder name of the id (``/`` as ``-``)


@pytest.mark.parametrize("algo", ["sac", "ppo", "td3"])
def test_a_shipped_file_has_every_training_id_with_normalize_and_is_success(algo: str) -> None:
    doc = yaml.safe_load(zoo.conf_file(algo).read_text())
    want = FLAT_IDS | ({wmr_gym.GOAL_ENV_ID} if algo == "sac" else set())
    assert set(doc) == want and all(i in gym.registry for i in doc)
    for env_id in FLAT_IDS:
        entry = doc[env_id]
        assert entry["normalize"]["norm_obs"] is True and entry["n_envs"] >= 1
        assert entry["monitor_kwargs"] == "dict(info_keywords=('is_success',))"
        if "buffer_size" in entry:  # sized to the step budget
            assert entry["buffer_size"] <= entry["n_timesteps"]


def test_an_unknown_algorithm_lists_the_shipped_files() -> None:
    with pytest.raises(ValueError, match=r"no RL Zoo hyperparameter file for 'dqn' \(shipped: ppo, sac, td3\)"):
        zoo.conf_file("dqn")


@pytest.fixture(scope="module")
def run(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """A zoo run: SAC with the shipped file, 2000 steps on 50-step episodes (tau 5 s at 100 ms)."""
    logs = tmp_path_factory.mktemp("logs")
    cmd = [
        sys.executable, "-m", "rl_zoo3.train", "--algo", "sac", "--env", wmr_gym.ENV_ID, "--gym-packages", "wmr_gym",
        "--conf-file", str(zoo.conf_file("sac")), "-n", "2000", "-f", str(logs), "--seed", "0", "--eval-freq", "-1",
        "--env-kwargs", "tau:5.0", "control_period:0.1", f"backend:'{os.environ['WMR_TEST_BACKEND']}'",
        "--hyperparams", "learning_starts:200", "buffer_size:2000", "n_envs:2", "policy_kwargs:dict(net_arch=[32, 32])",
    ]
    done = subprocess.run(cmd, capture_output=True, text=True, timeout=600, cwd=logs, env={**os.environ, "OMP_NUM_THREADS": "1"})
    assert done.returncode == 0, done.stdout[-3000:] + done.stderr[-3000:]
    folder = logs / "sac" / f"{RUN_ENV}_1"
    for f in (f"{RUN_ENV}.zip", f"{RUN_ENV}/config.yml", f"{RUN_ENV}/args.yml", f"{RUN_ENV}/vecnormalize.pkl", "0.monitor.csv"):
        assert (folder / f).is_file(), f
    return folder


def test_the_zoo_monitor_records_is_success(run: Path) -> None:
    header = (run / "0.monitor.csv").read_text().splitlines()[1]
    assert header.split(",")[-1] == "is_success"


def test_the_run_folder_gives_model_statistics_and_task_config(run: Path) -> None:
    p = resolve(str(run))
    assert p.name == "zoo-sac-1" and p.kind == "sac" and p.path == run / f"{RUN_ENV}.zip"
    assert p.control_period == 0.1 and p.trained_config["tau"] == 5.0
    assert p.normalizer is not None and p.normalizer.training is False
    obs = np.zeros((3, p.predictor.observation_space.shape[0]), dtype=np.float32)
    assert np.array_equal(p.act(obs), p.predictor.predict(p.normalizer.normalize_obs(obs), deterministic=True)[0])
    # the model zip inside the run gives the same
    assert resolve(str(run / f"{RUN_ENV}.zip")).control_period == 0.1


def test_the_zoo_round_trip_benchmarks_the_run_beside_the_baselines(run: Path, tmp_path: Path, backend: str) -> None:
    args = ["--suite", "random", "--episodes", "2", "--tau", "5", "--start-half-width", "1.0", "--no-progress", "--no-plots",
            "--policy", str(run), "--policy", "pi", "--policy", "stc", "--out", str(tmp_path), "--backend", backend]
    out = io.StringIO()
    with contextlib.redirect_stdout(out):
        assert bench_cli.main(args) == 0
    rows = read_csv(tmp_path / "episodes.csv")
    assert {(r["policy"], r["control_period_s"], r["steps"]) for r in rows} == {
        ("zoo-sac-1", 0.1, 50), ("pi", 0.1, 50), ("stc", 0.1, 50)
    }
    assert "control period 100 ms (every policy)" in out.getvalue()


def test_a_run_that_normalised_without_its_statistics_is_refused(run: Path, tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    import shutil

    copy = tmp_path / run.name
    shutil.copytree(run, copy)
    (copy / RUN_ENV / "vecnormalize.pkl").unlink()
    with pytest.raises(ValueError, match=r"config\.yml says the model was trained with VecNormalize .*vecnormalize\.pkl are missing"):
        resolve(str(copy))
    with contextlib.redirect_stdout(io.StringIO()):
        assert bench_cli.main(["--policy", str(copy), "--no-progress", "--no-plots", "--out", str(tmp_path / "o")]) == 2
    assert "vecnormalize.pkl are missing" in capsys.readouterr().err


def test_a_run_with_only_its_best_model_gives_that(run: Path, tmp_path: Path) -> None:
    import shutil

    copy = tmp_path / run.name
    shutil.copytree(run, copy)
    (copy / f"{RUN_ENV}.zip").rename(copy / "best_model.zip")
    p = resolve(str(copy))
    assert p.name == "zoo-sac-1-best" and p.path == copy / "best_model.zip" and p.normalizer is not None
    (copy / "best_model.zip").unlink()
    with pytest.raises(ValueError, match=r"no model in it \(looked for WMR-PoseRegulation-v0\.zip, best_model\.zip\)"):
        resolve(str(copy))
