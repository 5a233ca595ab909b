"""What one ``wmr-train`` run does: a recipe, overridden by the command line, continued from a
record when resuming.

Precedence, lowest first (as in RL Zoo): the recipe file, the record of the model resumed from
(its task config and hyperparameters, so the env matches the model), the task flags
(``--control-period``, ``--tau``, ...), then ``--config KEY=JSON`` and ``--hyper KEY=VALUE``
for single keys. ``--algo NAME`` without ``--recipe`` trains the recipe of that name.
"""

from __future__ import annotations

import argparse
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from ..models import detect_algorithm
from ..benchmark.run import LIMITS
from . import recipes
from . import record as records
from .normalize import stats_path
from .algos import parse_config, parse_hyper


@dataclass
class Settings:
    """A resolved run: everything :func:`wmr_gym.train.cli.main` needs besides paths."""

    recipe: str
    algo: str
    env_id: str
    num_envs: int
    timesteps: int
    time_budget_min: float | None
    #: Task config asked of the server (the record holds the config it resolved).
    config: dict[str, Any]
    #: SB3 keyword arguments of a new model (the recipe's, updated by ``--hyper``).
    hyper: dict[str, Any]
    #: Only the ``--hyper`` keys (and the TensorBoard dir): what a resumed model is loaded with.
    overrides: dict[str, Any]
    eval_every: int
    eval_episodes: int
    benchmark_episodes: int
    #: Benchmark suite of the evaluations and the closing benchmark (``random`` by default).
    eval_suite: str
    #: Success tolerance of the evaluations and the closing benchmark (model selection).
    tolerance_cm: float
    tolerance_deg: float
    #: ``VecNormalize`` keyword arguments (the recipe's, or the resumed model's record's); None: none.
    normalize: dict[str, Any] | None = None
    resume: Path | None = None
    #: The record of the model resumed from, if it has one.
    previous: dict[str, Any] | None = None


def _task_flags(args: argparse.Namespace) -> dict[str, Any]:
    flags = {
        "control_period": args.control_period,
        "tau": args.tau,
        "reference": args.reference,
        "start_half_width": args.start_half_width,
    }
    return {k: v for k, v in flags.items() if v is not None}


def resolve(args: argparse.Namespace) -> Settings:
    """The settings the parsed arguments describe; ``ValueError`` naming the problem."""
    resume: Path | None = args.resume
    previous = None
    if resume is not None:
        if not resume.is_file():
            raise ValueError(f"--resume {resume}: no such model file")
        previous = records.read(resume)
    name = args.recipe or args.algo or (previous or {}).get("recipe") or "sac"
    recipe = recipes.load(name)
    base_config = dict(previous["config"]) if previous else {**LIMITS, **recipe.config}
    config = {**base_config, **_task_flags(args), **parse_config(args.config)}
    overrides = parse_hyper(args.hyper)
    if args.tensorboard_log is not None:
        overrides["tensorboard_log"] = str(args.tensorboard_log)
    hyper = {**(previous["hyper"] if previous else recipe.hyper), **overrides}
    env_id = (previous or {}).get("env", recipe.env)
    if resume is not None:
        saved = detect_algorithm(resume)
        if saved != recipe.algo:
            raise ValueError(f"--resume {resume}: a {saved.upper()} model, but recipe {name} trains {recipe.algo.upper()}")
    if previous and previous.get("normalize") is not None and not stats_path(resume).is_file():
        raise ValueError(
            f"--resume {resume}: its record says it was trained with normalize {previous['normalize']}, "
            f"but its statistics {stats_path(resume).name} are not beside it"
        )
    num_envs = args.num_envs or (previous or {}).get("num_envs") or recipe.num_envs
    timesteps = args.timesteps or recipe.n_timesteps
    ev = recipe.eval
    return Settings(
        recipe=name,
        algo=recipe.algo,
        env_id=env_id,
        num_envs=int(num_envs),
        timesteps=int(timesteps),
        time_budget_min=args.time_budget_min if args.time_budget_min is not None else recipe.time_budget_min,
        config=config,
        hyper=hyper,
        overrides=overrides,
        eval_every=int(args.eval_every or ev.get("every") or max(timesteps // 10, num_envs)),
        eval_episodes=int(args.eval_episodes or ev.get("episodes", 32)),
        benchmark_episodes=int(args.benchmark_episodes or ev.get("benchmark_episodes", 100)),
        eval_suite=str(ev.get("suite", "random")),
        tolerance_cm=float(args.tolerance_cm if args.tolerance_cm is not None else ev.get("tolerance_cm", 5.0)),
        tolerance_deg=float(args.tolerance_deg if args.tolerance_deg is not None else ev.get("tolerance_deg", 5.0)),
        normalize=(previous or {}).get("normalize") if previous else recipe.normalize,
        resume=resume,
        previous=previous,
    )
