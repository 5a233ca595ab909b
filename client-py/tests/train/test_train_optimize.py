"""``wmr-train --optimize N`` runs N short optuna trials over a recipe, each with its own
sampled hyperparameters and evaluations, and writes the trials and the best one's settings."""

from __future__ import annotations

import contextlib
import csv
import io
import json
import os
from pathlib import Path

import pytest
import torch

from wmr_gym import train
from wmr_gym.train.algos import parse_hyper

torch.set_num_threads(1)
BACKEND = os.environ["WMR_TEST_BACKEND"]
TASK = ["--tau", "2", "--control-period", "0.1", "--start-half-width", "1.5", "--num-envs", "2",
        "--eval-every", "256", "--eval-episodes", "2", "--no-progress", "--backend", BACKEND]


@pytest.fixture(scope="module")
def study(tmp_path_factory: pytest.TempPathFactory) -> tuple[Path, str]:
    """Two trials of the ppo recipe, 512 steps each, the epochs fixed by ``--hyper``."""
    out = tmp_path_factory.mktemp("optimize")
    printed = io.StringIO()
    with contextlib.redirect_stdout(printed):
        code = train.main(["--recipe", "ppo", "--optimize", "2", "--timesteps", "512", "--hyper", "n_epochs=3", *TASK, "--out", str(out)])
    assert code == 0, printed.getvalue()
    return out, printed.getvalue()


def test_two_trials_run_with_their_own_hyperparameters(study: tuple[Path, str]) -> None:
    out, printed = study
    with (out / "trials.csv").open() as f:
        rows = list(csv.DictReader(f))
    assert [r["number"] for r in rows] == ["0", "1"] and {r["state"] for r in rows} == {"COMPLETE"}
    assert all(int(r["timesteps"]) >= 512 and -0.005 <= float(r["score"]) <= 1.0 for r in rows)
    assert (rows[0]["learning_rate"], rows[0]["n_steps"]) != (rows[1]["learning_rate"], rows[1]["n_steps"])
    for n in (0, 1):
        evals = (out / f"trial-{n}" / "evaluations.csv").read_text().splitlines()
        assert len(evals) >= 3  # header and an evaluation every 256 steps
        rec = json.loads((out / f"trial-{n}" / "model.json").read_text())
        assert rec["hyper"]["learning_rate"] == pytest.approx(float(rows[n]["learning_rate"]))
        assert rec["hyper"]["n_epochs"] == 3  # drawn too, but a --hyper key stays as given
        assert (out / f"trial-{n}" / "model.vecnormalize.pkl").exists()  # the recipe's normalize holds
    assert printed.count("wmr-train: trial ") == 2


def test_the_best_trial_is_written_as_flags_that_parse(study: tuple[Path, str]) -> None:
    out, printed = study
    best = json.loads((out / "best.json").read_text())
    with (out / "trials.csv").open() as f:
        scores = {int(r["number"]): float(r["score"]) for r in csv.DictReader(f)}
    assert best["trial"] == max(scores, key=lambda n: scores[n]) and best["score"] == pytest.approx(max(scores.values()))
    flags = [f.strip('"') for f in best["flags"].split("--hyper ") if f.strip()]
    assert parse_hyper([f.strip().strip('"') for f in flags]) == {k: v for k, v in best["hyper"].items() if k != "policy"}
    assert f"best trial {best['trial']}" in printed


def test_optimize_wants_a_trial_length(capsys: pytest.CaptureFixture[str], tmp_path: Path) -> None:
    assert train.main(["--recipe", "ppo", "--optimize", "2", "--out", str(tmp_path)]) == 2
    assert "--optimize needs each trial's length: --timesteps or --time-budget-min" in capsys.readouterr().err
