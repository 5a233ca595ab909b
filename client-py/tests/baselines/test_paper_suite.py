"""The paper's eight cases run through ``PI()`` / ``STC()`` over gymnasium give exactly the metrics
of ``wmr-server baseline --suite paper --controller both --json`` (same Rust model, stepped by the
server one gymnasium step at a time)."""

from __future__ import annotations

from typing import Callable

import gymnasium as gym
import pytest

import wmr_gym
from wmr_gym.baselines import PI, STC

FIELDS = wmr_gym.METRIC_NAMES


@pytest.fixture(scope="module")
def offline(offline_baseline: Callable[..., list[dict]]) -> dict[tuple[str, str], dict[str, object]]:
    """Metrics of every (scenario, controller) from the offline baseline command."""
    table = {(str(r["scenario"]), str(r["controller"])): r for r in offline_baseline()}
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
