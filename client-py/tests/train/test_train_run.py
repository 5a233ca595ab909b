"""A ``wmr-train`` run writes what RL users expect (Monitor CSV with ``is_success``, TensorBoard,
checkpoints with records), resumes with steps and wall time adding up, and saves the model
and its record on Ctrl-C or SIGTERM with one line and the signal's exit code."""

from __future__ import annotations

import contextlib
import io
import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest
import torch

from wmr_gym import train

torch.set_num_threads(1)
#: Episodes of 20 steps near the goal, a small network: a few hundred steps are many episodes.
TASK = ["--tau", "2", "--control-period", "0.1", "--start-half-width", "1.5",
        "--hyper", "learning_starts=100", "--hyper", "policy_kwargs={'net_arch': [32, 32]}",
        "--eval-episodes", "2", "--no-progress", "--no-benchmark"]
BACKEND = os.environ["WMR_TEST_BACKEND"]


def _train(args: list[str]) -> tuple[int, str]:
    printed = io.StringIO()
    with contextlib.redirect_stdout(printed):
        code = train.main([*args, *TASK, "--backend", BACKEND])
    return code, printed.getvalue()


@pytest.fixture(scope="module")
def run(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """400 steps of the sac recipe with checkpoints every 200 steps and a TensorBoard log."""
    out = tmp_path_factory.mktemp("run")
    code, printed = _train(["--recipe", "sac", "--timesteps", "400", "--save-freq", "200",
                            "--tensorboard-log", str(out / "tb"), "--out", str(out)])
    assert code == 0
    (out / "printed.txt").write_text(printed)
    return out


def test_monitor_csv_has_returns_and_is_success(run: Path) -> None:
    lines = (run / "monitor.csv").read_text().splitlines()
    assert lines[0].startswith("#") and lines[1] == "r,l,t,is_success"
    rows = [line.split(",") for line in lines[2:]]
    assert len(rows) >= 16 and all(r[1] == "20" and r[3] in ("True", "False") for r in rows)


def test_tensorboard_dir_is_written(run: Path) -> None:
    events = list((run / "tb").glob("sac_*/events.out.tfevents.*"))
    assert events and events[0].stat().st_size > 0


def test_checkpoints_carry_their_record_and_replay_buffer(run: Path) -> None:
    ck = run / "checkpoints"
    for steps in (200, 400):
        assert (ck / f"rl_model_{steps}_steps.zip").exists()
        assert (ck / f"rl_model_replay_buffer_{steps}_steps.pkl").exists()
        assert json.loads((ck / f"rl_model_{steps}_steps.json").read_text())["timesteps"] == steps


def test_each_checkpoint_says_its_size(run: Path) -> None:
    import re

    ck = run / "checkpoints"
    lines = [line for line in (run / "printed.txt").read_text().splitlines() if line.startswith("checkpoint ")]
    assert len(lines) == 2, lines
    for steps, line in zip((200, 400), lines):
        m = re.fullmatch(
            rf"checkpoint rl_model_{steps}_steps\.zip: model ([\d.]+) MB, replay buffer ([\d.]+) MB "
            rf"\((\d+) of (\d+) transitions filled\)", line,
        )
        assert m, line
        assert float(m[1]) == pytest.approx((ck / f"rl_model_{steps}_steps.zip").stat().st_size / 1e6, abs=0.05)
        assert float(m[2]) == pytest.approx((ck / f"rl_model_replay_buffer_{steps}_steps.pkl").stat().st_size / 1e6, abs=0.05)
        # SB3 calls back before it stores the step's transitions, one per env (4)
        assert int(m[3]) == steps - 4 and int(m[4]) == 500_000  # the recipe's buffer, sized to its budget


def test_record_holds_the_full_task_config_and_evaluations_have_returns(run: Path) -> None:
    rec = json.loads((run / "model.json").read_text())
    assert rec["recipe"] == "sac" and rec["algo"] == "sac" and rec["env"] == "WMR/PoseRegulation-v0"
    assert rec["timesteps"] == 400 and rec["seed"] == 0 and rec["num_envs"] == 4 and rec["wall_time_s"] > 0
    assert rec["config"]["control_period"] == 0.1 and "reward" in rec["config"] and "arena_radius" in rec["config"]
    assert rec["hyper"]["policy_kwargs"] == {"net_arch": [32, 32]}
    row = rec["evaluations"][-1]
    assert {"timesteps", "wall_s", "success_rate", "mean_return", "centre_cm_median", "orient_deg_median"} <= set(row)
    assert (run / "evaluations.csv").read_text().splitlines()[0].split(",")[3] == "mean_return"
    best = json.loads((run / "best_model.json").read_text())  # written when the best was saved
    assert best["timesteps"] == best["evaluations"][-1]["timesteps"]


def test_resume_continues_and_adds_up(run: Path, tmp_path: Path) -> None:
    before = json.loads((run / "model.json").read_text())
    code, printed = _train(["--resume", str(run / "model.zip"), "--timesteps", "200", "--out", str(tmp_path)])
    assert code == 0
    assert "resuming" in printed and "replay buffer of 400 transitions" in printed
    rec = json.loads((tmp_path / "model.json").read_text())
    assert rec["timesteps"] == 600 and rec["recipe"] == "sac"
    assert rec["wall_time_s"] == pytest.approx(before["wall_time_s"] + rec["runs"][-1]["wall_time_s"], abs=0.11)
    assert [r["timesteps"] for r in rec["runs"]] == [400, 600]
    assert rec["runs"][-1]["resumed_from"] == str(run / "model.zip")
    assert [e["timesteps"] for e in rec["evaluations"]][-1] == 600
    assert list(tmp_path.glob("resumed-400.monitor.csv"))


@pytest.mark.parametrize("sig, code", [(signal.SIGINT, 130), (signal.SIGTERM, 143)])
def test_a_signal_saves_model_and_record_with_one_line(sig: int, code: int, tmp_path: Path) -> None:
    cmd = [sys.executable, "-W", "error", "-m", "wmr_gym.train", "--recipe", "sac", "--timesteps", "1000000",
           *TASK, "--backend", BACKEND, "--out", str(tmp_path)]
    proc = subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    try:
        assert proc.stdout is not None
        first = proc.stdout.readline()
        assert first.startswith("wmr-train: training SAC"), first + proc.stderr.read()  # type: ignore[union-attr]
        time.sleep(1.5)  # well into training (past learning_starts)
        proc.send_signal(sig)
        out, err = proc.communicate(timeout=60)
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.wait()
    assert proc.returncode == code, err
    assert "Traceback" not in err and err.strip() == "", err
    lines = out.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith(f"wmr-train: interrupted by {signal.Signals(sig).name} at "), out
    assert lines[0].endswith(f"saved {tmp_path / 'model.zip'}")
    rec = json.loads((tmp_path / "model.json").read_text())
    assert rec["timesteps"] > 100 and rec["runs"][-1]["interrupted"] == signal.Signals(sig).name
    assert f"at {rec['timesteps']} steps" in lines[0]
    assert (tmp_path / "model.zip").stat().st_size > 10_000 and (tmp_path / "model_replay_buffer.pkl").exists()
