"""``python -m wmr_gym.train``: train an SB3 policy on the task, then benchmark it beside PI and STC.

The training env is :class:`wmr_gym.sb3.SB3VecEnv` (the package's native vector env, one
server round trip per batch) on the task's random starts, goals and disturbances; the
evaluation and the closing benchmark use the ``random`` suite of :mod:`wmr_gym.benchmark` at
the training control period, so the table compares the model and the controllers on the
same episodes and the same discretisation. Writes into ``--out``: ``model.zip`` with its
training record ``model.json``, ``best_model.zip`` (best evaluation), ``evaluations.csv`` and
the benchmark's files under ``benchmark/``.
"""

from __future__ import annotations

import argparse
import copy
import json
import sys
import time
from pathlib import Path
from typing import Any

from ..benchmark.policies import Policy, load_model, meta_path, resolve
from ..benchmark.run import V_MAX, W_MAX, run_benchmark, write_outputs
from ..benchmark.runner import EpisodeVectorEnv
from ..benchmark.suites import build_suite
from ..benchmark.cli import _Help
from .algos import ALGOS, make_model, parse_config, parse_hyper
from .callbacks import ProgressBar, SuiteEval, TimeBudget


def parser() -> argparse.ArgumentParser:
    """The argument parser."""
    p = argparse.ArgumentParser(
        prog="wmr-train",
        description="Train an SB3 policy on the wmr-gym pose-regulation task and benchmark it beside PI and STC.",
        formatter_class=_Help,
    )
    p.add_argument("--algo", choices=ALGOS, default="sac", help="SB3 algorithm")
    p.add_argument("--timesteps", type=int, default=100_000, help="environment steps to train for")
    p.add_argument("--num-envs", type=int, default=8, help="envs of the training vector env")
    p.add_argument("--seed", type=int, default=0, help="seed of the model, the training episodes and the benchmark")
    p.add_argument("--control-period", type=float, default=0.05, help="control period of training and evaluation, s")
    p.add_argument("--tau", type=float, default=30.0, help="horizon tau, s")
    p.add_argument("--reference", choices=["paper", "centre"], default="centre", help="reference in the observation")
    p.add_argument("--start-half-width", type=float, default=5.0, help="random starts in goal + [-h, h]^2, m")
    p.add_argument(
        "--config", action="append", default=[], metavar="KEY=JSON",
        help="task config entry of the training env, repeatable, e.g. 'reward={\"position\": 30}'",
    )
    p.add_argument("--hyper", action="append", default=[], metavar="KEY=VALUE", help="algorithm keyword argument, repeatable")
    p.add_argument("--eval-every", type=int, default=None, help="timesteps between evaluations (default: timesteps / 10)")
    p.add_argument("--eval-episodes", type=int, default=32, help="episodes of each evaluation (fixed random suite, seed + 1)")
    p.add_argument("--benchmark-episodes", type=int, default=100, help="episodes of the closing random-suite benchmark")
    p.add_argument("--tolerance-cm", type=float, default=5.0, help="success: final centre error below this")
    p.add_argument("--tolerance-deg", type=float, default=5.0, help="success: |final orientation error| below this")
    p.add_argument("--out", type=Path, default=Path("out/train"), help="output directory")
    p.add_argument("--backend", choices=["server", "local"], default="server", help="server (shared memory) or local (in-process)")
    p.add_argument("--server-name", default=None, help="server name to attach to, started if none answers")
    p.add_argument(
        "--threads", type=int, default=1,
        help="torch threads; 1 is fastest for these small networks on a 2-core machine (0: torch's choice)",
    )
    p.add_argument("--time-budget-min", type=float, default=None, help="stop training after this many minutes")
    p.add_argument("--no-plots", action="store_true", help="no PNGs from the closing benchmark")
    p.add_argument("--no-progress", action="store_true", help="no progress bars")
    return p


def main(argv: list[str] | None = None) -> int:
    """Trains, saves, evaluates and benchmarks as the arguments say; returns the exit code."""
    args = parser().parse_args(argv)
    try:
        hyper = parse_hyper(args.hyper)
        extra = parse_config(args.config)
    except ValueError as e:
        print(f"wmr-train: {e}", file=sys.stderr)
        return 2
    if args.threads:
        import torch

        torch.set_num_threads(args.threads)
    from ..sb3 import SB3VecEnv

    config: dict[str, Any] = {
        "tau": args.tau,
        "control_period": args.control_period,
        "reference": args.reference,
        "start_half_width": args.start_half_width,
        "v_max": V_MAX,
        "w_max": W_MAX,
        **extra,
    }
    out: Path = args.out
    out.mkdir(parents=True, exist_ok=True)
    bench_kw = {
        "control_period": args.control_period,
        "tau": args.tau,
        "reference": args.reference,
        "start_half_width": args.start_half_width,
    }
    eval_suite = build_suite("random", episodes=args.eval_episodes, seed=args.seed + 1, **bench_kw)
    env = SB3VecEnv(args.num_envs, backend=args.backend, server_name=args.server_name, **config)
    env.seed(args.seed)
    eval_env = EpisodeVectorEnv(
        min(args.eval_episodes, 64), backend=args.backend, server_name=args.server_name, **config
    )
    try:
        model = make_model(args.algo, env, seed=args.seed, hyper=copy.deepcopy(hyper))
        bar = ProgressBar(args.timesteps, enabled=not args.no_progress)
        ev = SuiteEval(
            eval_suite, eval_env, every=args.eval_every or max(args.timesteps // 10, args.num_envs),
            v_max=V_MAX, w_max=W_MAX, tolerance_cm=args.tolerance_cm, tolerance_deg=args.tolerance_deg,
            log_path=out / "evaluations.csv", best_path=out / "best_model", progress=bar,
        )
        t0 = time.perf_counter()
        callbacks: list[Any] = [bar, ev]
        if args.time_budget_min:
            callbacks.append(TimeBudget(args.time_budget_min * 60.0))
        model.learn(args.timesteps, callback=callbacks)
        wall = time.perf_counter() - t0
        if not ev.rows or ev.rows[-1]["timesteps"] != model.num_timesteps:
            ev.evaluate()  # the final model is evaluated too (and may be the best)
        model.save(str(out / "model"))
    finally:
        env.close()
        eval_env.close()
    record = {
        "algo": args.algo,
        "timesteps": int(model.num_timesteps),
        "wall_time_s": round(wall, 1),
        "num_envs": args.num_envs,
        "seed": args.seed,
        "config": config,
        "hyper": hyper,
        "evaluations": ev.rows,
    }
    for name in ("model", "best_model"):
        if (out / f"{name}.zip").exists():
            meta_path(out / f"{name}.zip").write_text(json.dumps(record, indent=1, default=str) + "\n")
    print(
        f"trained {args.algo.upper()} for {record['timesteps']} timesteps in {wall:.1f} s "
        f"({record['timesteps'] / max(wall, 1e-9):.0f} steps/s, {args.num_envs} envs); saved {out / 'model.zip'}"
    )
    return _closing_benchmark(args, out, bench_kw, record)


def _closing_benchmark(args: argparse.Namespace, out: Path, bench_kw: dict[str, Any], record: dict[str, Any]) -> int:
    """The benchmark table of the trained (and best) model beside PI and STC on ``random``."""
    policies = [
        Policy(f"{args.algo}-final", args.algo, load_model(args.algo, out / "model.zip"), source=str(out / "model.zip"), meta=record),
    ]
    if (out / "best_model.zip").exists():
        policies.append(
            Policy(f"{args.algo}-best", args.algo, load_model(args.algo, out / "best_model.zip"), source=str(out / "best_model.zip"), meta=record)
        )
    policies += [resolve("pi"), resolve("stc")]
    suite = build_suite("random", episodes=args.benchmark_episodes, seed=args.seed, **bench_kw)
    bench = run_benchmark(
        [suite], policies, tolerance_cm=args.tolerance_cm, tolerance_deg=args.tolerance_deg, seed=args.seed,
        backend=args.backend, server_name=args.server_name, progress=not args.no_progress,
    )
    print(bench.report())
    write_outputs(bench, out / "benchmark", plots=not args.no_plots)
    print(f"benchmark files in {out / 'benchmark'}/")
    return 0
