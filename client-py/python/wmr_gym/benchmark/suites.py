"""Benchmark suites: the episodes to run, each a reset seed plus reset options, from ``--seed``.

Every policy of a benchmark runs exactly these episodes, so all of them see the same starts,
goals and disturbance realisations: starts and goals are written into the reset options, and
what the server draws itself (a ``random_constant`` disturbance, sensor noise) comes from the
episode's reset seed, mapped to a server seed exactly as :class:`wmr_gym.PoseRegulationEnv`
maps ``reset(seed=...)``. So any benchmark row can be replayed with
``env.reset(seed=row.seed, options=row.options)`` on a single env.

Episode i of a random-start suite depends only on (seed, i), not on the number of episodes, so
``--episodes 10`` runs the first ten episodes of ``--episodes 1000``.

Suites:

- ``paper``: the eight cases of Sec. V (Figs. 4 and 7) at the paper's settings: 5 ms control
  period, tau = 30 s, d = (0.1, -0.1), l = 0.1 m; reference ``paper`` unless told otherwise.
- ``random``: N starts uniform in [-5, 5]^2 m with any heading, goal at the origin with any
  heading, at the paper's settings (as ``wmr-server baseline --suite random`` defines it).
- disturbance variants on the same starts and goals: ``constant`` (d = (0.2, -0.2), twice the
  paper's), ``sinusoids`` (the paper's d plus two sinusoids, time-varying), ``random-constant``
  (d uniform in [-0.2, 0.2]^2, drawn per episode) and ``noise`` (the paper's d, Gaussian noise of
  1 cm and 1 deg on the measured pose).

The disturbance models of ``random`` and the variants are the rows of
:data:`wmr_gym.variants.VARIANTS`, the table that also registers each as an env id
(``WMR/PoseRegulation-<suite>-v0``), so training on an id and benchmarking on its suite meet
the same disturbances.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from .. import _core
from .. import variants as _variants
from ..registration import PAPER_CASES

#: The paper's settings (Sec. V).
PAPER_TAU = 30.0
PAPER_CONTROL_PERIOD = 0.005
#: Half width of the square random starts are drawn from, m (as ``wmr-server baseline``).
START_HALF_WIDTH = 5.0

#: Disturbance and noise of each random-start suite (reset options merged into each episode):
#: the rows of :data:`wmr_gym.variants.VARIANTS` that are suites, each also an env id.
VARIANTS: dict[str, dict[str, Any]] = {v.name: v.options for v in _variants.VARIANTS if v.suite}

#: Every suite name, in the order ``--suite all`` runs them.
SUITE_NAMES: tuple[str, ...] = ("paper", *VARIANTS)


@dataclass(frozen=True)
class Episode:
    """One episode of a suite: what ``env.reset(seed=seed, options=options)`` is given."""

    index: int
    name: str
    seed: int
    options: dict[str, Any]

    @property
    def steps(self) -> int:
        """Control periods in the episode, as the server counts them: round(tau / period)."""
        return max(1, round(self.options["tau"] / self.options["control_period"]))


@dataclass(frozen=True)
class Suite:
    """A named list of episodes plus the session config they run in."""

    name: str
    episodes: tuple[Episode, ...]
    reference: str
    control_period: float
    tau: float
    description: str
    config: dict[str, Any] = field(default_factory=dict)

    @property
    def total_steps(self) -> int:
        """Env steps of the whole suite for one policy (sizes the progress bar)."""
        return sum(e.steps for e in self.episodes)


def _episode_rng(seed: int, index: int) -> np.random.Generator:
    """The generator of episode `index`: depends on (seed, index) only."""
    return np.random.default_rng([seed, index])


def _reset_seed(rng: np.random.Generator) -> int:
    return int(rng.integers(0, _core.SEED_BOUND))


def build_suite(
    name: str,
    *,
    episodes: int = 100,
    seed: int = 0,
    reference: str | None = None,
    control_period: float | None = None,
    tau: float | None = None,
    start_half_width: float = START_HALF_WIDTH,
) -> Suite:
    """The suite `name` (see the module doc) with N = `episodes` (ignored by ``paper``).

    `reference` defaults to ``paper`` for the paper suite (the paper's own construction) and
    ``centre`` for the others (the task's default, where the baselines regulate the centre);
    `control_period` and `tau` default to the paper's 5 ms and 30 s; random starts are drawn
    in [-h, h]^2 with h = `start_half_width` (5 m, as ``wmr-server baseline``).
    """
    cp = PAPER_CONTROL_PERIOD if control_period is None else float(control_period)
    horizon = PAPER_TAU if tau is None else float(tau)
    if not (cp > 0 and horizon > 0 and cp <= horizon):
        raise ValueError(f"need 0 < control_period <= tau, got {cp} and {horizon}")
    common = {"tau": horizon, "control_period": cp}
    eps: list[Episode] = []
    if name == "paper":
        ref = reference or "paper"
        for i, case in enumerate(PAPER_CASES):
            rng = _episode_rng(seed, i)
            opts = {"scenario": case, **common, "reference": ref}
            eps.append(Episode(i, case, _reset_seed(rng), opts))
        desc = "the paper's eight cases (Figs. 4 and 7), d = (0.1, -0.1)"
    elif name in VARIANTS:
        if episodes < 1:
            raise ValueError(f"--episodes must be at least 1, got {episodes}")
        ref = reference or "centre"
        h = float(start_half_width)
        if not h >= 0:
            raise ValueError(f"start_half_width must be >= 0, got {h}")
        for i in range(episodes):
            rng = _episode_rng(seed, i)
            start = [float(rng.uniform(-h, h)), float(rng.uniform(-h, h)), float(rng.uniform(-180, 180))]
            goal = [0.0, 0.0, float(rng.uniform(0, 360))]
            opts = {"start": start, "goal": goal, **common, "reference": ref, **VARIANTS[name]}
            eps.append(Episode(i, f"{name}-{i}", _reset_seed(rng), opts))
        desc = f"random starts in [-{h:g}, {h:g}]^2 m, goal at the origin, any headings; " + _describe(
            VARIANTS[name]
        )
    else:
        raise ValueError(f"unknown suite {name!r} (known: {', '.join(SUITE_NAMES)}, all)")
    return Suite(name, tuple(eps), ref, cp, horizon, desc, {"tau": horizon, "control_period": cp, "reference": ref})


def _describe(variant: dict[str, Any]) -> str:
    d = variant["disturbance"]
    if isinstance(d, list):
        text = f"d = ({d[0]}, {d[1]})"
    elif d["kind"] == "sinusoids":
        text = f"d = ({d['offset'][0]}, {d['offset'][1]}) + {len(d['terms'])} sinusoids"
    else:
        text = f"d uniform in [{d['low'][0]}, {d['high'][0]}] x [{d['low'][1]}, {d['high'][1]}] per episode"
    if "noise" in variant:
        n = variant["noise"]
        text += f", pose noise {n['position_std'] * 100:g} cm / {math.degrees(n['heading_std']):g} deg"
    return text


def expand(names: list[str]) -> list[str]:
    """Suite names with ``all`` expanded and duplicates dropped, order kept."""
    out: list[str] = []
    for n in names:
        for m in SUITE_NAMES if n == "all" else (n,):
            if m not in out:
                out.append(m)
    return out
