"""CleanRL's SAC and PPO scripts, adapted to gymnasium 1.x in ``examples/``, log an episodic
return on this env: a few hundred steps on 20-step episodes print CleanRL's
``episodic_return=`` lines with the returns the env served."""

from __future__ import annotations

import os
import re
import subprocess
import sys
from pathlib import Path

import pytest

EXAMPLES = Path(__file__).resolve().parents[3] / "examples"
#: 20-step episodes: tau 2 s at 100 ms.
KWARGS = '{"tau": 2.0, "control_period": 0.1, "backend": "%s"}'


def _run(script: str, args: list[str], cwd: Path, backend: str) -> str:
    cmd = [sys.executable, str(EXAMPLES / script), "--env-kwargs", KWARGS % backend, "--no-cuda", *args]
    done = subprocess.run(cmd, capture_output=True, text=True, timeout=600, cwd=cwd, env={**os.environ, "OMP_NUM_THREADS": "1"})
    assert done.returncode == 0, done.stdout[-3000:] + done.stderr[-3000:]
    return done.stdout


def _returns(stdout: str) -> list[tuple[int, float]]:
    return [(int(s), float(r)) for s, r in re.findall(r"global_step=(\d+), episodic_return=(-?[\d.e+-]+)", stdout)]


@pytest.mark.parametrize(
    ("script", "args"),
    [
        ("cleanrl_sac.py", ["--total-timesteps", "300", "--learning-starts", "100", "--batch-size", "32"]),
        ("cleanrl_ppo.py", ["--total-timesteps", "256", "--num-steps", "128", "--num-minibatches", "4", "--update-epochs", "1"]),
    ],
)
def test_a_cleanrl_script_logs_episodic_returns(script: str, args: list[str], tmp_path: Path, backend: str) -> None:
    out = _run(script, args, tmp_path, backend)
    found = _returns(out)
    # 20-step episodes: one return per episode end, at steps 19, 39, ... (SAC counts from 0,
    # PPO counts env steps from 1)
    assert len(found) >= 5, out[-2000:]
    steps = [s for s, _ in found]
    assert all(b - a == 20 for a, b in zip(steps, steps[1:])), steps
    assert all(abs(r) < 1e4 for _, r in found)
    runs = list((tmp_path / "runs").iterdir())
    assert len(runs) == 1 and any(runs[0].glob("events.out.tfevents.*"))
