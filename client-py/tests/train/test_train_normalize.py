"""A recipe with ``normalize`` trains under SB3's ``VecNormalize`` and keeps its statistics with
every model: ``NAME.vecnormalize.pkl`` beside ``NAME.zip`` (final, best, checkpoints), the
keyword arguments in the record; evaluations use the training statistics; ``--resume``
continues them, and refuses a model whose statistics are missing."""

from __future__ import annotations

import contextlib
import io
import json
import os
import pickle
from pathlib import Path

import numpy as np
import pytest
import torch
from stable_baselines3.common.vec_env import VecNormalize

from wmr_gym import train
from wmr_gym.models import load_model
from wmr_gym.train import normalize, recipes

torch.set_num_threads(1)
BACKEND = os.environ["WMR_TEST_BACKEND"]
#: 20-step episodes near the goal; PPO rollouts of 4 x 256 steps, a small network.
TASK = ["--tau", "2", "--control-period", "0.1", "--start-half-width", "1.5", "--num-envs", "4",
        "--hyper", "n_steps=256", "--hyper", "batch_size=256", "--hyper", "n_epochs=2",
        "--hyper", "policy_kwargs={'net_arch': [32, 32]}",
        "--eval-episodes", "4", "--no-progress", "--no-benchmark", "--backend", BACKEND]


def _train(*args: str) -> tuple[int, str]:
    printed = io.StringIO()
    with contextlib.redirect_stdout(printed):
        code = train.main([*args, *TASK])
    return code, printed.getvalue()


@pytest.fixture(scope="module")
def run(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """3072 steps of the ppo recipe (VecNormalize), checkpoints every 1024 steps."""
    out = tmp_path_factory.mktemp("ppo")
    code, _ = _train("--recipe", "ppo", "--timesteps", "3072", "--eval-every", "1024", "--save-freq", "1024", "--out", str(out))
    assert code == 0
    return out


def _stats(path: Path) -> VecNormalize:
    with path.open("rb") as f:
        vn = pickle.load(f)
    assert isinstance(vn, VecNormalize)
    return vn


def test_the_ppo_recipe_normalises_observations_and_rewards() -> None:
    r = recipes.load("ppo")
    assert r.normalize == {"norm_obs": True, "norm_reward": True}
    assert r.num_envs == 64 and r.hyper["n_steps"] == 128 and r.hyper["policy_kwargs"]["log_std_init"] == -1.0


def test_every_saved_model_has_its_statistics_and_record_key(run: Path) -> None:
    for name in ("model", "best_model", "checkpoints/rl_model_1024_steps", "checkpoints/rl_model_3072_steps"):
        zip_ = run / f"{name}.zip"
        assert zip_.exists() and normalize.stats_path(zip_).exists(), name
        assert json.loads(zip_.with_suffix(".json").read_text())["normalize"] == {"norm_obs": True, "norm_reward": True}
    final = _stats(run / "model.vecnormalize.pkl")
    early = _stats(run / "checkpoints" / "rl_model_1024_steps.vecnormalize.pkl")
    assert final.obs_rms.count > early.obs_rms.count > 1000  # running statistics, saved as they stood
    assert final.norm_reward and final.gamma == recipes.load("ppo").hyper["gamma"]  # reward scaled at the algo's discount
    assert np.all(final.obs_rms.var[:2] > 0.01)  # positions vary over the episodes: real statistics


def test_a_normalised_model_predicts_through_its_statistics(run: Path) -> None:
    model = load_model("ppo", run / "model.zip")
    norm = normalize.for_saved(model, run / "model.zip")
    obs = np.zeros((3, *norm.observation_space.shape), dtype=np.float32)
    obs[:, 0] = [2.0, -1.0, 0.5]
    expected, _ = model.predict(_stats(run / "model.vecnormalize.pkl").normalize_obs(obs), deterministic=True)
    assert np.array_equal(norm.predict(obs)[0], expected)
    assert not np.array_equal(norm.predict(obs)[0], model.predict(obs, deterministic=True)[0])


def test_resume_continues_the_statistics(run: Path, tmp_path: Path) -> None:
    code, printed = _train("--resume", str(run / "model.zip"), "--timesteps", "1024", "--out", str(tmp_path))
    assert code == 0, printed
    before, after = _stats(run / "model.vecnormalize.pkl"), _stats(tmp_path / "model.vecnormalize.pkl")
    assert after.obs_rms.count == pytest.approx(before.obs_rms.count + 1024, abs=8)
    assert json.loads((tmp_path / "model.json").read_text())["timesteps"] == 3072 + 1024


def test_missing_statistics_are_refused_with_their_name(run: Path, tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    for f in ("model.zip", "model.json"):
        (tmp_path / f).write_bytes((run / f).read_bytes())
    assert train.main(["--resume", str(tmp_path / "model.zip"), "--timesteps", "256", *TASK, "--out", str(tmp_path / "o")]) == 2
    err = capsys.readouterr().err
    assert "trained with normalize" in err and "model.vecnormalize.pkl are not beside it" in err
    with pytest.raises(ValueError, match=r"model.zip: trained with VecNormalize, but its statistics model.vecnormalize.pkl"):
        normalize.for_saved(load_model("ppo", tmp_path / "model.zip"), tmp_path / "model.zip")


def test_a_bad_normalize_key_names_the_recipe(tmp_path: Path) -> None:
    bad = tmp_path / "mine.yml"
    bad.write_text("description: x\nalgo: ppo\nenv: WMR/PoseRegulation-v0\nnormalize: {norm_obs: true, clip: 5}\n")
    with pytest.raises(recipes.RecipeError, match=r"mine.yml: unknown normalize keys clip \(known: norm_obs"):
        recipes.parse(bad)


def test_the_closing_benchmark_normalises_once_as_the_benchmark_does(tmp_path: Path) -> None:
    """The table that ends a run is the standalone benchmark's for the same models and suite."""
    from wmr_gym.benchmark import build_suite, resolve_all, run_benchmark

    printed = io.StringIO()
    args = [a for a in TASK if a != "--no-benchmark"]
    with contextlib.redirect_stdout(printed):
        code = train.main(["--recipe", "ppo", "--timesteps", "1024", "--benchmark-episodes", "6",
                           "--no-plots", "--out", str(tmp_path), *args])
    assert code == 0
    rows = json.loads((tmp_path / "benchmark" / "episodes.json").read_text())
    rows = rows["episodes"] if isinstance(rows, dict) else rows
    closing = [r["final_centre_error_m"] for r in rows if r["policy"] == "ppo-final"]
    suite = build_suite("random", episodes=6, seed=0, control_period=0.1, tau=2.0, reference="centre", start_half_width=1.5)
    policies = resolve_all([str(tmp_path / "model.zip")], seed=0)
    alone = run_benchmark([suite], policies, seed=0, backend=BACKEND, progress=False)
    expected = [r["final_centre_error_m"] for r in alone.records]
    assert len(closing) == 6 and closing == expected
