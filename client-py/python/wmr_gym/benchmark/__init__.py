"""Benchmark controllers and learned policies on identical, seeded episodes of the task.

``python -m wmr_gym.benchmark --suite paper --policy pi --policy stc`` runs the paper's eight
cases with both of its controllers and prints the table; ``--suite random --episodes 200
--policy sac:model.zip`` compares a trained model with them. From Python::

    from wmr_gym.benchmark import build_suite, resolve_all, run_benchmark, write_outputs

    bench = run_benchmark([build_suite("paper")], resolve_all(["pi", "stc"]))
    print(bench.report())
    write_outputs(bench, Path("out/benchmark"))

Modules: :mod:`.suites` (episodes), :mod:`.policies` (``--policy`` names, and the config and
control period each model runs at), :mod:`.normalization` (a model's VecNormalize statistics),
:mod:`.zoo` (RL Zoo run folders), :mod:`.observations` (Dict observations for HER models),
:mod:`.runner`
(batches on the vector env), :mod:`.records` (rows, stats, CSV/JSON), :mod:`.table`,
:mod:`.figures` (which plots), :mod:`.run` (the whole run), :mod:`.cli`.
"""

from __future__ import annotations

from .policies import Policy, resolve, resolve_all
from .run import Benchmark, run_benchmark, write_outputs
from .suites import SUITE_NAMES, Episode, Suite, build_suite

__all__ = [
    "Benchmark",
    "Episode",
    "Policy",
    "SUITE_NAMES",
    "Suite",
    "build_suite",
    "resolve",
    "resolve_all",
    "run_benchmark",
    "write_outputs",
]
