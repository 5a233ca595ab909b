"""Suite definitions: seeded, prefix-stable, at the paper's settings unless told otherwise."""

from __future__ import annotations

import pytest

from wmr_gym.benchmark.suites import SUITE_NAMES, build_suite, expand
from wmr_gym.registration import PAPER_CASES


def test_paper_suite_is_the_eight_cases_at_paper_settings() -> None:
    s = build_suite("paper", episodes=3)  # --episodes does not shrink the paper suite
    assert [e.name for e in s.episodes] == list(PAPER_CASES)
    assert all(e.options["control_period"] == 0.005 and e.options["tau"] == 30.0 for e in s.episodes)
    assert s.reference == "paper" and all(e.steps == 6000 for e in s.episodes)
    assert build_suite("paper", reference="centre").episodes[0].options["reference"] == "centre"


def test_random_suites_are_seeded_and_prefix_stable() -> None:
    a, b = build_suite("random", episodes=10, seed=5), build_suite("random", episodes=100, seed=5)
    assert a.episodes == b.episodes[:10]
    c = build_suite("random", episodes=10, seed=6)
    assert all(x.options["start"] != y.options["start"] for x, y in zip(a.episodes, c.episodes))
    assert len({e.seed for e in b.episodes}) == 100
    for e in b.episodes:
        x, y, th = e.options["start"]
        assert abs(x) <= 5 and abs(y) <= 5 and -180 <= th < 180 and 0 <= e.options["goal"][2] < 360


def test_variants_share_starts_and_differ_in_disturbance() -> None:
    suites = {n: build_suite(n, episodes=4, seed=1) for n in SUITE_NAMES if n != "paper"}
    starts = {n: [e.options["start"] for e in s.episodes] for n, s in suites.items()}
    assert all(v == starts["random"] for v in starts.values())
    dist = {n: str(s.episodes[0].options["disturbance"]) for n, s in suites.items()}
    assert dist["random"] == str([0.1, -0.1]) and len(set(dist.values())) == 4  # noise keeps the paper's d
    assert "noise" in suites["noise"].episodes[0].options


def test_names_and_arguments_are_checked() -> None:
    assert expand(["paper", "all"]) == list(SUITE_NAMES)
    with pytest.raises(ValueError, match="unknown suite"):
        build_suite("fig9")
    with pytest.raises(ValueError, match="episodes"):
        build_suite("random", episodes=0)
    with pytest.raises(ValueError, match="control_period"):
        build_suite("random", control_period=40.0)
