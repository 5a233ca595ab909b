"""Command line of the benchmark: ``python -m wmr_gym.benchmark`` (console script ``wmr-benchmark``)."""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

from ..cli_help import HelpFormatter
from ..errors import WmrError
from .policies import BUILTIN, ESTIMATORS, assign_control_periods, resolve_all, with_estimator
from .run import run_benchmark, write_outputs
from .suites import SUITE_NAMES, build_suite, expand


def parser() -> argparse.ArgumentParser:
    """The argument parser (also used by ``wmr_gym.train`` for its closing benchmark)."""
    p = argparse.ArgumentParser(
        prog="wmr-benchmark",
        description=(
            "Compare the paper's PI and STC controllers, random/zero actions and saved SB3 models on "
            "identical seeded episodes of the wmr-gym pose-regulation task; print a table and write "
            "episodes.csv, episodes.json, table.txt and plots/*.png."
        ),
        formatter_class=HelpFormatter,
    )
    p.add_argument(
        "--suite", action="append", choices=[*SUITE_NAMES, "all"], metavar="NAME",
        help=f"suite to run, repeatable: {', '.join(SUITE_NAMES)}, all (default: paper)",
    )
    p.add_argument(
        "--policy", action="append", metavar="NAME|PATH",
        help=(
            f"policy, repeatable: {', '.join(BUILTIN)}, a baseline on an estimate (pi+ekf, stc+ekf+ff: "
            "+ff cancels the estimated d), pretrained:NAME (a model shipped in wmr_gym.pretrained), "
            "a saved SB3 model PATH(.zip) or ALGO:PATH, an RL Zoo run folder (logs/ALGO/ENV_N) "
            "(default: pi, stc)"
        ),
    )
    p.add_argument(
        "--estimator", choices=ESTIMATORS, default=None,
        help="also run each of pi and stc on this estimator's pose, without and with feed-forward of its d",
    )
    p.add_argument("--episodes", type=int, default=100, help="episodes of each random-start suite (paper: always 8)")
    p.add_argument("--seed", type=int, default=0, help="seed of starts, goals, disturbance draws and random actions")
    p.add_argument("--out", type=Path, default=Path("out/benchmark"), help="output directory")
    p.add_argument("--tolerance-cm", type=float, default=5.0, help="success: final centre error below this")
    p.add_argument("--tolerance-deg", type=float, default=5.0, help="success: |final orientation error| below this")
    p.add_argument(
        "--reference", choices=["paper", "centre"], default=None,
        help="baseline reference (default: paper for the paper suite, centre for the others)",
    )
    p.add_argument(
        "--control-period", type=float, default=None,
        help=(
            "control period of every policy, s (default: each model the period of its training record, "
            "required for a model without one, and the other policies the models' period, once per "
            "period when they differ; with no model, the paper's 0.005)"
        ),
    )
    p.add_argument(
        "--baseline-period", type=float, action="append", default=None, metavar="SECONDS",
        help=(
            "also run pi, stc, random and zero at this control period, repeatable (e.g. the paper's 0.005 "
            "beside a 50 ms model); each period gets its own rows, named pi@5ms ..."
        ),
    )
    p.add_argument("--tau", type=float, default=None, help="horizon tau, s (default: the paper's 30)")
    p.add_argument("--start-half-width", type=float, default=5.0, help="random starts in [-h, h]^2, m")
    p.add_argument("--num-envs", type=int, default=64, help="episodes stepped together per server round trip")
    p.add_argument("--trace-episodes", type=int, default=8, help="episodes per suite traced for path plots")
    p.add_argument("--backend", choices=["server", "local"], default="server", help="server (shared memory) or local (in-process)")
    p.add_argument("--server-name", default=None, help="server name to attach to, started if none answers (default: per-user name)")
    p.add_argument("--no-plots", action="store_true", help="skip the PNG plots")
    p.add_argument("--no-progress", action="store_true", help="no progress bar")
    return p


def main(argv: list[str] | None = None) -> int:
    """Runs the benchmark the arguments describe; prints the table; returns the exit code."""
    args = parser().parse_args(argv)
    if args.num_envs < 1:
        print("--num-envs must be at least 1", file=sys.stderr)
        return 2
    try:
        specs = args.policy or ["pi", "stc"]
        policies = resolve_all(with_estimator(specs, args.estimator) if args.estimator else specs, seed=args.seed)
        policies = assign_control_periods(policies, args.control_period, tuple(args.baseline_period or ()))
        periods = {p.control_period for p in policies if p.control_period is not None}
        # the suite's own period is the one every policy runs at, when there is one
        period = args.control_period if args.control_period is not None or len(periods) != 1 else periods.pop()
        suites = [
            build_suite(
                n, episodes=args.episodes, seed=args.seed, reference=args.reference,
                control_period=period, tau=args.tau, start_half_width=args.start_half_width,
            )
            for n in expand(args.suite or ["paper"])
        ]
    except ValueError as e:
        print(f"wmr-benchmark: {e}", file=sys.stderr)
        return 2
    for p in policies:
        _warn_config(p.name, p.meta, suites)
    started = time.perf_counter()
    try:
        bench = run_benchmark(
            suites, policies, tolerance_cm=args.tolerance_cm, tolerance_deg=args.tolerance_deg, seed=args.seed,
            num_envs=args.num_envs, backend=args.backend, server_name=args.server_name,
            trace_episodes=args.trace_episodes, progress=not args.no_progress,
        )
    except (ValueError, WmrError) as e:
        print(f"wmr-benchmark: {e}", file=sys.stderr)
        return 1
    elapsed = time.perf_counter() - started
    print(bench.report())
    files = write_outputs(bench, args.out, plots=not args.no_plots)
    print(f"{len(bench.records)} episodes in {elapsed:.1f} s; wrote {len(files)} files to {args.out}/")
    return 0


def _warn_config(name: str, meta: dict, suites: list) -> None:
    """Notes on stderr where a model's training horizon differs from a suite's (the suite's tau
    is the task; a model's control period, reference and config are its own, see policies)."""
    trained = (meta.get("config") or {}).get("tau")
    for s in suites:
        if trained is not None and trained != s.tau:
            print(f"note: {name} was trained with tau={trained}, suite {s.name} runs tau={s.tau}", file=sys.stderr)
