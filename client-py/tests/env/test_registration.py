"""The registered ids: one per variant of the table that also defines the benchmark suites, each
with the suite's disturbance, ``max_episode_steps`` = tau / control period (the env's own end),
no ``reward_threshold``; every id is listed in the README and in ``help(wmr_gym)``."""

from __future__ import annotations

import pydoc
from pathlib import Path

import gymnasium as gym
import numpy as np
import pytest

import wmr_gym
from wmr_gym.benchmark.suites import SUITE_NAMES, build_suite
from wmr_gym.registration import all_ids
from wmr_gym.variants import VARIANTS, disturbance_model

README = Path(__file__).resolve().parents[3] / "README.md"


def test_every_id_is_registered_once_with_a_vector_entry_point() -> None:
    ids = all_ids()
    assert len(ids) == len(set(ids)) == 2 + 8 + len(VARIANTS)
    assert all(i in gym.registry for i in ids)
    assert all(gym.spec(i).vector_entry_point for i in ids if i != wmr_gym.GOAL_ENV_ID)
    assert all(gym.spec(i).reward_threshold is None for i in ids)


def test_each_suite_is_a_variant_id_with_the_same_disturbance() -> None:
    suites = [v for v in VARIANTS if v.suite]
    assert [v.name for v in suites] == [n for n in SUITE_NAMES if n != "paper"]
    for v in suites:
        episode = build_suite(v.name, episodes=1).episodes[0].options
        kwargs = gym.spec(v.env_id).kwargs
        assert kwargs["disturbance"] == disturbance_model(episode["disturbance"]), v.name
        assert kwargs.get("noise") == episode.get("noise"), v.name


@pytest.mark.parametrize("variant", VARIANTS, ids=lambda v: v.name)
def test_a_variant_episode_ends_at_max_episode_steps(variant, backend: str) -> None:
    spec = gym.spec(variant.env_id)
    assert spec.max_episode_steps == round(spec.kwargs["tau"] / spec.kwargs["control_period"]) == 600
    env = gym.make(variant.env_id, backend=backend)
    try:
        served = env.unwrapped.task_spec["config"]
        assert served["control_period"] == 0.05 and served["tau"] == 30.0
        if variant.config.get("residual"):
            assert served["residual"] == variant.config["residual"]
        env.reset(seed=0)
        steps, term, trunc = 0, False, False
        while not (term or trunc):
            _, _, term, trunc, info = env.step(np.zeros(2, dtype=np.float32))
            steps += 1
        # the env ends itself at t = tau (terminated) on the step the limit is reached
        assert steps == spec.max_episode_steps and term and "metrics" in info
    finally:
        env.close()


def test_paper_ids_last_their_6000_steps() -> None:
    for case in wmr_gym.PAPER_CASES:
        assert gym.spec(wmr_gym.paper_id(case)).max_episode_steps == 6000


def test_the_readme_and_help_list_every_id() -> None:
    readme = README.read_text(encoding="utf-8")
    text = pydoc.render_doc(wmr_gym, renderer=pydoc.plaintext)
    for i in all_ids():
        shown = i if not i.startswith("WMR/Paper-") else "WMR/Paper-<case>-v0"
        assert shown in readme, i
        assert shown in text, i
