"""The benchmark is fair to learned models: a model runs at the control period (and in the task
config) of its record, an outside model needs ``--control-period``, a differing flag warns;
the baselines run at the models' period by default, so a table compares like with like; the
return column is the sum of the served rewards, marked by group where runs differ; HER (Dict)
models run; ``pretrained:`` names are checked."""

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

from wmr_gym import pretrained, train
from wmr_gym.benchmark import cli as bench_cli
from wmr_gym.benchmark.policies import ControlPeriodWarning, resolve
from wmr_gym.benchmark.records import read_csv
from wmr_gym.train import record as records

torch.set_num_threads(1)
#: Short episodes: 20 steps at 100 ms, 400 at the baselines' 5 ms.
SUITE = ["--suite", "random", "--episodes", "2", "--tau", "2", "--start-half-width", "1.0", "--no-progress", "--no-plots"]


def _bench(args: list[str], out: Path, backend: str) -> int:
    with contextlib.redirect_stdout(io.StringIO()):
        return bench_cli.main([*SUITE, *args, "--out", str(out), "--backend", backend])


@pytest.fixture(scope="module")
def model(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """An (untrained) PPO model saved at 100 ms with the record wmr-train writes beside it."""
    from stable_baselines3 import PPO

    from wmr_gym.sb3 import SB3VecEnv

    out = tmp_path_factory.mktemp("model")
    env = SB3VecEnv(1, backend=os.environ["WMR_TEST_BACKEND"], tau=2.0, control_period=0.1)
    try:
        PPO("MlpPolicy", env, n_steps=64, batch_size=64, device="cpu", seed=0).save(str(out / "ppo"))
        config = dict(env.venv.task_spec["config"])
    finally:
        env.close()
    records.write(out / "ppo.zip", records.make(
        recipe="ppo", algo="ppo", env_id="WMR/PoseRegulation-v0", timesteps=0, wall_time_s=0.0, seed=0,
        num_envs=1, config=config, hyper={}, evaluations=[],
    ))
    return out / "ppo.zip"


def test_a_model_runs_at_the_control_period_of_its_record(model: Path, tmp_path: Path, backend: str) -> None:
    assert _bench(["--policy", str(model), "--policy", "pi"], tmp_path, backend) == 0
    rows = read_csv(tmp_path / "episodes.csv")
    assert {r["control_period_s"] for r in rows if r["policy"] == "ppo"} == {0.1}
    assert {r["control_period_s"] for r in rows if r["policy"] == "pi"} == {0.1}  # the model's, by default
    assert {r["steps"] for r in rows} == {20}
    a = [(r["start_x_m"], r["goal_theta_deg"], r["d1_at_start"]) for r in rows if r["policy"] == "ppo"]
    assert a == [(r["start_x_m"], r["goal_theta_deg"], r["d1_at_start"]) for r in rows if r["policy"] == "pi"]
    assert all(json.loads(r["options"])["control_period"] == r["control_period_s"] for r in rows)


def test_the_table_says_every_period_and_all_returns_compare(model: Path, tmp_path: Path, backend: str) -> None:
    assert _bench(["--policy", str(model), "--policy", "pi", "--policy", "stc"], tmp_path, backend) == 0
    table = (tmp_path / "table.txt").read_text()
    assert "control period 100 ms (every policy)" in table and "5 ms" not in table
    summary_rows = [line for line in table.splitlines() if line.startswith(("ppo ", "pi ", "stc "))]
    assert len(summary_rows) == 3 and all(line.split()[1:3] == ["100", "ms"] for line in summary_rows)
    assert "so all compare" in table
    meta = json.loads((tmp_path / "episodes.json").read_text())["meta"]
    assert [s["control_period_s"] for s in meta["suites"]] == [0.1]


def test_models_of_two_periods_get_the_baselines_at_each(model: Path, tmp_path: Path, backend: str) -> None:
    slow = tmp_path / "slow.zip"
    shutil.copy(model, slow)
    rec = json.loads(model.with_suffix(".json").read_text())
    rec["config"]["control_period"] = 0.05
    slow.with_suffix(".json").write_text(json.dumps(rec))
    assert _bench(["--policy", str(model), "--policy", str(slow), "--policy", "pi"], tmp_path / "o", backend) == 0
    rows = read_csv(tmp_path / "o" / "episodes.csv")
    periods = {(r["policy"], r["control_period_s"]) for r in rows}
    assert periods == {("ppo", 0.1), ("slow", 0.05), ("pi@100ms", 0.1), ("pi@50ms", 0.05)}
    table = (tmp_path / "o" / "table.txt").read_text()
    assert "control period ppo 100 ms, slow 50 ms, pi@50ms 50 ms, pi@100ms 100 ms" in table
    # two groups of (period, reward config): every return carries its letter, the legend the rule
    ret = {line.split()[0]: line.split()[-1] for line in table.splitlines() if line.split()[:1] in (["ppo"], ["slow"], ["pi@100ms"], ["pi@50ms"]) and "mean" in line}
    assert ret == {"ppo": "A", "slow": "B", "pi@50ms": "B", "pi@100ms": "A"}
    assert "compare only within one letter" in table


def test_a_baseline_period_adds_rows_of_its_own(model: Path, tmp_path: Path, backend: str) -> None:
    assert _bench(["--policy", str(model), "--policy", "stc", "--baseline-period", "0.05"], tmp_path, backend) == 0
    rows = read_csv(tmp_path / "episodes.csv")
    assert {(r["policy"], r["control_period_s"], r["steps"]) for r in rows} == {
        ("ppo", 0.1, 20), ("stc@50ms", 0.05, 40), ("stc@100ms", 0.1, 20)
    }


def test_a_flag_that_differs_from_the_record_warns_and_wins(model: Path, tmp_path: Path, backend: str) -> None:
    with pytest.warns(ControlPeriodWarning, match=r"trained at control period 0\.1 s.*--control-period 0\.05"):
        assert _bench(["--policy", str(model), "--control-period", "0.05"], tmp_path, backend) == 0
    assert {r["control_period_s"] for r in read_csv(tmp_path / "episodes.csv")} == {0.05}


def test_a_model_without_record_needs_the_flag(model: Path, tmp_path: Path, backend: str, capsys: pytest.CaptureFixture[str]) -> None:
    bare = tmp_path / "bare.zip"
    shutil.copy(model, bare)
    assert _bench(["--policy", str(bare)], tmp_path / "o", backend) == 2
    err = capsys.readouterr().err
    assert "no training record" in err and "bare.json" in err and "--control-period" in err
    assert _bench(["--policy", str(bare), "--control-period", "0.1"], tmp_path / "o", backend) == 0


def test_the_return_column_is_the_sum_of_the_served_rewards(model: Path, tmp_path: Path, backend: str) -> None:
    import gymnasium as gym

    from wmr_gym.baselines import STC

    assert _bench(["--policy", "stc", "--policy", str(model), "--control-period", "0.1"], tmp_path, backend) == 0
    rows = read_csv(tmp_path / "episodes.csv")
    summary = json.loads((tmp_path / "episodes.json").read_text())["summary"]
    assert all("return" in s and np.isfinite(s["return"]["mean"]) for s in summary)
    assert "return" in (tmp_path / "table.txt").read_text()
    row = next(r for r in rows if r["policy"] == "stc")
    env = gym.make("WMR/PoseRegulation-v0", backend=backend, v_max=1.0, w_max=3.0, tau=2.0, control_period=0.1)
    try:
        obs, _ = env.reset(seed=row["seed"], options=json.loads(row["options"]))
        total, done = 0.0, False
        while not done:
            obs, r, term, trunc, _ = env.step(STC().predict(obs)[0])
            total, done = total + float(r), term or trunc
    finally:
        env.close()
    assert row["return"] == pytest.approx(total, rel=1e-5)


def test_an_unknown_pretrained_name_lists_the_known_ones(tmp_path: Path, backend: str, capsys: pytest.CaptureFixture[str]) -> None:
    with pytest.raises(ValueError, match="no pretrained model 'nope' \\(known: "):
        resolve("pretrained:nope")
    assert _bench(["--policy", "pretrained:nope"], tmp_path, backend) == 2
    assert "no pretrained model 'nope'" in capsys.readouterr().err


def test_a_pretrained_model_loads_with_its_record(model: Path, tmp_path: Path, monkeypatch: pytest.MonkeyPatch, backend: str) -> None:
    shutil.copy(model, tmp_path / "tiny.zip")
    shutil.copy(model.with_suffix(".json"), tmp_path / "tiny.json")
    monkeypatch.setattr(pretrained, "DIRECTORY", tmp_path)
    assert pretrained.list() == ["tiny"] and pretrained.record("tiny")["recipe"] == "ppo"
    assert type(pretrained.load("tiny")).__name__ == "PPO"
    p = resolve("pretrained:tiny")
    assert p.name == "pretrained-tiny" and p.control_period == 0.1
    with pytest.raises(ValueError, match="known: tiny"):
        pretrained.path("other")
    assert _bench(["--policy", "pretrained:tiny"], tmp_path / "o", backend) == 0


def test_a_her_model_runs_in_the_benchmark(tmp_path: Path, backend: str) -> None:
    args = ["--recipe", "sac-her", "--timesteps", "300", "--tau", "2", "--control-period", "0.1",
            "--start-half-width", "1.0", "--hyper", "learning_starts=100", "--hyper", "policy_kwargs={'net_arch': [32, 32]}",
            "--eval-episodes", "2", "--no-benchmark", "--no-progress", "--out", str(tmp_path), "--backend", backend]
    with contextlib.redirect_stdout(io.StringIO()):
        assert train.main(args) == 0
    rec = json.loads((tmp_path / "model.json").read_text())
    assert rec["env"] == "WMR/PoseRegulationGoal-v0" and rec["hyper"]["replay_buffer_class"] == "HerReplayBuffer"
    assert rec["evaluations"]  # the Dict model was evaluated on the flat suite
    assert _bench(["--policy", str(tmp_path / "model.zip"), "--policy", "stc"], tmp_path / "b", backend) == 0
    rows = read_csv(tmp_path / "b" / "episodes.csv")
    assert [r["control_period_s"] for r in rows if r["policy"] == "model"] == [0.1, 0.1]
    assert all(np.isfinite(r["return"]) for r in rows)


def test_a_dict_model_for_other_goal_observations_says_both_shapes(tmp_path: Path, backend: str) -> None:
    from gymnasium import spaces

    from wmr_gym.benchmark.observations import adapter
    from wmr_gym.sb3 import SB3VecEnv

    env = SB3VecEnv(1, backend=backend, tau=2.0, control_period=0.1)
    try:
        spec = env.venv.task_spec
    finally:
        env.close()
    box = spaces.Box(-1, 1, (5,))
    odd = spaces.Dict({"observation": box, "achieved_goal": spaces.Box(-1, 1, (4,)), "desired_goal": spaces.Box(-1, 1, (4,))})
    with pytest.raises(ValueError, match=r"Dict observations of shapes .*'observation': \(5,\).*builds .*'observation': \("):
        adapter("m", odd, spec)
    with pytest.raises(ValueError, match=r"shape \(5,\), the benchmark env serves \(\d+,\)"):
        adapter("m", box, spec)
