"""The targets' verdicts: a target is met only when every run meets it."""

from report import median_targets, median_targets_text


def _run(value: float, goal: float = 3.0) -> list[dict]:
    return [{"target": "t", "value": value, "goal": f">= {goal}", "met": value >= goal}]


def test_a_target_missed_in_one_run_is_not_met_though_its_median_is():
    runs = [_run(v) for v in (3.5, 2.9, 3.4)]
    (t,) = median_targets(runs)
    assert t["value"] == 3.4 and t["met"] is False and t["runs_met"] == 2
    assert "NOT met (2 of 3 runs)" in median_targets_text(runs, [t])


def test_met_in_every_run():
    (t,) = median_targets([_run(v) for v in (3.1, 3.2)])
    assert t["met"] is True and t["runs_met"] == 2
