"""The paper's eight cases run through ``PI()`` / ``STC()`` over gymnasium give exactly the metrics
of ``wmr-server baseline --suite paper --controller both --json`` (same Rust model, stepped by the
server one gymnasium step at a time)."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import gymnasium as gym
import pytest

import wmr_gym  # noqa: F401  (registers the ids)
from wmr_gym.baselines import PI, STC

ROOT = Path(__file__).resolve().parents[2]
FIELDS = (
    "final_point_error_m",
    "final_centre_error_m",
    "final_orientation_error_deg",
    "tracking_mse_m2",
    "peak_v",
    "peak_w",
)


def _baseline_command() -> list[str]:
    """The ``wmr-server`` binary of this checkout (the newer of the release and debug builds;
    ``cargo test`` builds the debug one); without one, the same CLI run from the package
    (``python -m wmr_gym.server``)."""
    built = [ROOT / "target" / p / "wmr-server" for p in ("release", "debug")]
    built = [exe for exe in built if exe.exists()]
    if built:
        return [str(max(built, key=lambda exe: exe.stat().st_mtime))]
    return [sys.executable, "-m", "wmr_gym.server"]


@pytest.fixture(scope="module")
def offline() -> dict[tuple[str, str], dict[str, object]]:
    """Metrics of every (scenario, controller) from the offline baseline command."""
    out = subprocess.run(
        [*_baseline_command(), "baseline", "--suite", "paper", "--controller", "both", "--json"],
        capture_output=True,
        text=True,
        check=True,
        timeout=300,
    )
    rows = [json.loads(line) for line in out.stdout.splitlines() if line.strip()]
    table = {(str(r["scenario"]), str(r["controller"])): r for r in rows}
    assert len(table) == 16, sorted(table)
    return table


@pytest.mark.parametrize("controller", ["pi", "stc"])
def test_paper_suite_through_gymnasium_equals_wmr_server_baseline(
    controller: str, offline: dict[tuple[str, str], dict[str, object]], backend: str
) -> None:
    policy = PI() if controller == "pi" else STC()
    env = gym.make("WMR/PoseRegulation-v0", backend=backend)
    try:
        for case in wmr_gym.PAPER_CASES:
            obs, _ = env.reset(seed=0, options={"scenario": case, "reference": "paper"})
            done = False
            while not done:
                action, _ = policy.predict(obs)
                obs, _, term, trunc, info = env.step(action)
                done = term or trunc
            got = info["metrics"]
            want = offline[(case, controller)]
            for f in FIELDS:
                assert got[f] == want[f], (case, controller, f, got[f], want[f])
    finally:
        env.close()
