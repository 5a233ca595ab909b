"""Seeded benchmarks: the same command writes identical files, every policy sees the same
episodes whatever the batching, and a row replays on a single env to the same metrics."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

import wmr_gym
from wmr_gym.baselines import STC
from wmr_gym.benchmark import cli
from wmr_gym.benchmark.records import METRICS, read_csv

#: Short episodes so each run takes well under a second.
FAST = ["--tau", "8", "--control-period", "0.05", "--episodes", "3", "--no-plots", "--no-progress"]
SUITES = ["--suite", "random", "--suite", "sinusoids", "--suite", "random-constant", "--suite", "noise"]
POLICIES = ["--policy", "pi", "--policy", "stc", "--policy", "random", "--policy", "zero"]


def _run(out: Path, backend: str, *extra: str) -> Path:
    assert cli.main([*SUITES, *POLICIES, *FAST, "--backend", backend, "--out", str(out), *extra]) == 0
    return out


def test_same_command_twice_identical_files(tmp_path: Path, backend: str) -> None:
    a = _run(tmp_path / "a", backend, "--seed", "3")
    b = _run(tmp_path / "b", backend, "--seed", "3")
    assert (a / "episodes.csv").read_bytes() == (b / "episodes.csv").read_bytes()
    assert (a / "episodes.json").read_bytes() == (b / "episodes.json").read_bytes()
    c = _run(tmp_path / "c", backend, "--seed", "4")
    assert (a / "episodes.csv").read_bytes() != (c / "episodes.csv").read_bytes()


def test_batching_does_not_change_any_episode(tmp_path: Path, backend: str) -> None:
    """3 episodes in batches of 2 (the last one padded) or all at once: the same rows."""
    a = _run(tmp_path / "a", backend, "--num-envs", "2")
    b = _run(tmp_path / "b", backend, "--num-envs", "5")
    assert (a / "episodes.csv").read_bytes() == (b / "episodes.csv").read_bytes()


def test_every_policy_sees_the_same_episodes(tmp_path: Path, backend: str) -> None:
    rows = read_csv(_run(tmp_path / "a", backend) / "episodes.csv")
    setup = ("seed", "start_x_m", "start_y_m", "start_theta_deg", "goal_theta_deg", "d1_at_start", "d2_at_start", "options")
    for suite in ("random", "sinusoids", "random-constant", "noise"):
        per_episode: dict[int, set[tuple]] = {}
        for r in rows:
            if r["suite"] == suite:
                per_episode.setdefault(r["episode"], set()).add(tuple(r[k] for k in setup))
        assert sorted(per_episode) == [0, 1, 2]
        assert all(len(v) == 1 for v in per_episode.values()), suite  # one setup per episode
        assert len({next(iter(v)) for v in per_episode.values()}) == 3  # episodes differ
    # a random constant disturbance is drawn per episode, inside its range
    d = {r["episode"]: (r["d1_at_start"], r["d2_at_start"]) for r in rows if r["suite"] == "random-constant"}
    assert len(set(d.values())) == 3 and all(abs(x) <= 0.2 and abs(y) <= 0.2 for x, y in d.values())
    # the same starts in every random-start suite: only the disturbance differs
    starts = {(r["suite"], r["episode"]): (r["start_x_m"], r["start_y_m"]) for r in rows}
    assert all(starts[("noise", i)] == starts[("random", i)] for i in range(3))


def test_a_row_replays_on_the_single_env(tmp_path: Path, backend: str) -> None:
    """A benchmark row (noisy suite, so the seed matters) replays through gym's reset API."""
    rows = read_csv(_run(tmp_path / "a", backend) / "episodes.csv")
    row = next(r for r in rows if r["suite"] == "noise" and r["policy"] == "stc" and r["episode"] == 1)
    env = wmr_gym.PoseRegulationEnv(backend=backend, v_max=1.0, w_max=3.0)
    try:
        obs, _ = env.reset(seed=row["seed"], options=json.loads(row["options"]))
        policy, done = STC(), False
        while not done:
            obs, _, term, trunc, info = env.step(policy.predict(obs)[0])
            done = term or trunc
    finally:
        env.close()
    assert info["metrics"]["steps"] == row["steps"]
    for k in METRICS:
        assert info["metrics"][k] == row[k], k
    other = next(r for r in rows if r["suite"] == "random" and r["policy"] == "stc" and r["episode"] == 1)
    assert not np.isclose(other["final_centre_error_m"], row["final_centre_error_m"], rtol=0, atol=1e-12)


def test_unknown_names_are_errors(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    assert cli.main(["--policy", "nosuch", "--out", str(tmp_path)]) == 2
    assert "nosuch" in capsys.readouterr().err
    with pytest.raises(SystemExit):
        cli.main(["--suite", "nosuch"])
