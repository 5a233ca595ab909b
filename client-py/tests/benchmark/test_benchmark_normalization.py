"""A model trained behind VecNormalize acts in the benchmark on observations normalised with its
saved statistics (``NAME.vecnormalize.pkl`` beside a package model, ``pretrained:`` too), and
a model whose record says it was normalised but whose statistics are missing is refused."""

from __future__ import annotations

import contextlib
import io
import json
import os
import shutil
from pathlib import Path

import numpy as np
import pytest
import torch

from wmr_gym import pretrained
from wmr_gym.benchmark import cli as bench_cli
from wmr_gym.benchmark.normalization import normalize_kwargs, stats_path
from wmr_gym.benchmark.policies import resolve
from wmr_gym.benchmark.records import read_csv
from wmr_gym.train import record as records

torch.set_num_threads(1)
SUITE = ["--suite", "random", "--episodes", "2", "--tau", "2", "--start-half-width", "1.0", "--no-progress", "--no-plots"]
NORMALIZE = {"norm_obs": True, "norm_reward": True, "clip_obs": 10.0}


def _bench(args: list[str], out: Path, backend: str) -> int:
    with contextlib.redirect_stdout(io.StringIO()):
        return bench_cli.main([*SUITE, *args, "--out", str(out), "--backend", backend])


@pytest.fixture(scope="module")
def model(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """A PPO model trained 256 steps behind VecNormalize at 100 ms, saved as wmr-train saves
    one: ``ppo.zip``, ``ppo.vecnormalize.pkl`` and the record with ``"normalize"``."""
    from stable_baselines3 import PPO
    from stable_baselines3.common.vec_env import VecNormalize

    from wmr_gym.sb3 import SB3VecEnv

    out = tmp_path_factory.mktemp("normalized")
    raw = SB3VecEnv(2, backend=os.environ["WMR_TEST_BACKEND"], tau=2.0, control_period=0.1)
    env = VecNormalize(raw, **NORMALIZE)
    try:
        PPO("MlpPolicy", env, n_steps=128, batch_size=64, n_epochs=1, device="cpu", seed=0).learn(256).save(str(out / "ppo"))
        env.save(str(stats_path(out / "ppo.zip")))
        config = dict(raw.venv.task_spec["config"])
    finally:
        env.close()
    rec = records.make(
        recipe="ppo", algo="ppo", env_id="WMR/PoseRegulation-v0", timesteps=256, wall_time_s=0.0, seed=0,
        num_envs=2, config=config, hyper={}, evaluations=[],
    )
    records.write(out / "ppo.zip", {**rec, "normalize": NORMALIZE})
    return out / "ppo.zip"


def test_the_model_acts_on_its_normalised_observations(model: Path) -> None:
    import pickle

    p = resolve(str(model))
    assert p.normalizer is not None and p.normalizer.training is False
    with stats_path(model).open("rb") as f:
        stats = pickle.load(f)
    obs = np.random.default_rng(0).uniform(-1.0, 1.0, (16, p.predictor.observation_space.shape[0])).astype(np.float32)
    want, _ = p.predictor.predict(stats.normalize_obs(obs), deterministic=True)
    raw, _ = p.predictor.predict(obs, deterministic=True)
    assert np.array_equal(p.act(obs), want)
    assert not np.allclose(want, raw), "statistics that change nothing would not test their use"


def test_a_normalised_model_runs_in_the_benchmark(model: Path, tmp_path: Path, backend: str) -> None:
    assert _bench(["--policy", str(model), "--policy", "pi"], tmp_path, backend) == 0
    rows = read_csv(tmp_path / "episodes.csv")
    assert {r["control_period_s"] for r in rows} == {0.1} and len(rows) == 4


def test_missing_statistics_are_refused_by_name(model: Path, tmp_path: Path, backend: str, capsys: pytest.CaptureFixture[str]) -> None:
    bare = tmp_path / "bare.zip"
    shutil.copy(model, bare)
    shutil.copy(model.with_suffix(".json"), bare.with_suffix(".json"))
    with pytest.raises(ValueError, match=r"bare\.vecnormalize\.pkl are missing"):
        resolve(str(bare))
    assert _bench(["--policy", str(bare)], tmp_path / "o", backend) == 2
    err = capsys.readouterr().err
    assert "trained with VecNormalize" in err and "bare.vecnormalize.pkl" in err


def test_a_pretrained_model_uses_its_statistics(model: Path, tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    for suffix in (".zip", ".json", ".vecnormalize.pkl"):
        shutil.copy(model.with_name("ppo" + suffix), tmp_path / ("tiny" + suffix))
    monkeypatch.setattr(pretrained, "DIRECTORY", tmp_path)
    assert resolve("pretrained:tiny").normalizer is not None
    (tmp_path / "tiny.vecnormalize.pkl").unlink()
    with pytest.raises(ValueError, match=r"tiny\.vecnormalize\.pkl are missing"):
        resolve("pretrained:tiny")


def test_a_record_without_normalize_needs_no_statistics(model: Path, tmp_path: Path) -> None:
    plain = tmp_path / "plain.zip"
    shutil.copy(model, plain)
    rec = json.loads(model.with_suffix(".json").read_text())
    del rec["normalize"]
    plain.with_suffix(".json").write_text(json.dumps(rec))
    assert resolve(str(plain)).normalizer is None


def test_normalize_entries_are_read_as_the_zoo_writes_them() -> None:
    assert normalize_kwargs(True) == {} and normalize_kwargs(False) is None and normalize_kwargs(None) is None
    assert normalize_kwargs("dict(norm_obs=True, norm_reward=False)") == {"norm_obs": True, "norm_reward": False}
    assert normalize_kwargs({"norm_obs": False}) == {"norm_obs": False}
    with pytest.raises(ValueError, match=r"normalize = .__import__.*: want true, false, a mapping"):
        normalize_kwargs("__import__('os').system('true')")


def test_statistics_of_another_observation_shape_are_refused(model: Path, tmp_path: Path) -> None:
    import gymnasium as gym
    from stable_baselines3.common.vec_env import DummyVecEnv, VecNormalize

    other = tmp_path / "other.zip"
    shutil.copy(model, other)
    shutil.copy(model.with_suffix(".json"), other.with_suffix(".json"))
    pendulum = VecNormalize(DummyVecEnv([lambda: gym.make("Pendulum-v1")]))  # observations of shape (3,)
    pendulum.save(str(stats_path(other)))
    pendulum.close()
    with pytest.raises(ValueError, match=r"other\.vecnormalize\.pkl are of observations of shape \(3,\), the model takes \(\d+,\)"):
        resolve(str(other))
