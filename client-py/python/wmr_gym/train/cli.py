"""``python -m wmr_gym.train`` (``wmr-train``): train an SB3 policy on the task from a recipe,
then benchmark it beside PI and STC.

``--recipe NAME`` reads ``recipes/NAME.yml`` (``--list-recipes`` lists them); the command line
overrides single keys (:mod:`.settings`). The training env is the recipe's env id in SB3's
``VecMonitor``; the evaluation and the closing benchmark use the ``random`` suite of
:mod:`wmr_gym.benchmark` at the training control period, so the table compares the model and
the controllers on the same episodes and the same discretisation. Writes into ``--out``:
``model.zip`` with its record ``model.json`` (and ``model_replay_buffer.pkl`` for off-policy
algorithms, for ``--resume``; ``model.vecnormalize.pkl`` for a recipe with ``normalize``),
``best_model.zip``/``.json`` (best evaluation), ``evaluations.csv``, ``monitor.csv`` (SB3 Monitor: return, length, ``is_success`` per
episode), ``checkpoints/`` with ``--save-freq``, and the benchmark's files under ``benchmark/``.
Ctrl-C or SIGTERM saves the model and its record and exits 130 or 143 (:mod:`.interrupt`).
``--optimize N`` runs a hyperparameter search instead (:mod:`.optimize`).
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path
from typing import Any

from ..benchmark.policies import resolve
from ..benchmark.run import run_benchmark, write_outputs
from ..benchmark.runner import EpisodeVectorEnv
from ..benchmark.suites import build_suite
from ..cli_help import HelpFormatter
from ..errors import WmrError
from . import normalize, recipes
from . import record as records
from .algos import SB3_ALGOS, SBX_ALGOS, load_model, make_model, single_threaded_xla
from .callbacks import ProgressBar, RecordedCheckpoint, SuiteEval, TimeBudget
from .envs import make_vec_env, monitored, served_config
from .interrupt import StopOnSignal
from .settings import Settings, resolve as resolve_settings


def parser() -> argparse.ArgumentParser:
    """The argument parser; flags without a default take the recipe's value."""
    p = argparse.ArgumentParser(
        prog="wmr-train",
        description="Train an SB3 policy on the wmr-gym pose-regulation task and benchmark it beside PI and STC.",
        formatter_class=HelpFormatter,
    )
    which = p.add_mutually_exclusive_group()
    which.add_argument("--recipe", default=None, help="hyperparameter recipe shipped in the package (see --list-recipes; default: sac)")
    which.add_argument("--algo", choices=SB3_ALGOS, default=None, help="SB3 algorithm: trains the recipe of that name")
    p.add_argument("--list-recipes", action="store_true", help="list the shipped recipes and exit")
    p.add_argument("--timesteps", type=int, default=None, help="environment steps to train for (default: the recipe's n_timesteps)")
    p.add_argument("--num-envs", type=int, default=None, help="envs of the training vector env (default: the recipe's)")
    p.add_argument("--seed", type=int, default=0, help="seed of the model, the training episodes and the benchmark")
    p.add_argument("--control-period", type=float, default=None, help="control period of training and evaluation, s (default: the recipe's)")
    p.add_argument("--tau", type=float, default=None, help="horizon tau, s (default: the recipe's)")
    p.add_argument("--reference", choices=["paper", "centre"], default=None, help="reference in the observation (default: the recipe's)")
    p.add_argument("--start-half-width", type=float, default=None, help="random starts in goal + [-h, h]^2, m (default: the recipe's)")
    p.add_argument(
        "--config", action="append", default=[], metavar="KEY=JSON",
        help="task config entry of the training env, repeatable, e.g. 'reward={\"position\": 30}'",
    )
    p.add_argument(
        "--hyper", action="append", default=[], metavar="KEY=VALUE",
        help="SB3 keyword argument, repeatable, any key (verbose=1, device=cpu, policy_kwargs={...})",
    )
    p.add_argument("--tensorboard-log", type=Path, default=None, help="TensorBoard log directory (SB3's tensorboard_log)")
    p.add_argument("--save-freq", type=int, default=0, help="checkpoint every N env steps into OUT/checkpoints (0: none)")
    p.add_argument("--resume", type=Path, default=None, metavar="ZIP", help="continue training this model (and its replay buffer beside it)")
    p.add_argument("--eval-every", type=int, default=None, help="timesteps between evaluations (default: the recipe's, else timesteps / 10)")
    p.add_argument("--eval-episodes", type=int, default=None, help="episodes of each evaluation (fixed random suite, seed + 1; default: the recipe's)")
    p.add_argument("--benchmark-episodes", type=int, default=None, help="episodes of the closing random-suite benchmark (default: the recipe's)")
    p.add_argument("--tolerance-cm", type=float, default=None, help="success: final centre error below this (default: the recipe's eval tolerance, else 5)")
    p.add_argument("--tolerance-deg", type=float, default=None, help="success: |final orientation error| below this (default: the recipe's, else 5)")
    p.add_argument("--out", type=Path, default=Path("out/train"), help="output directory")
    p.add_argument("--backend", choices=["server", "local"], default="server", help="server (shared memory) or local (in-process)")
    p.add_argument("--server-name", default=None, help="server name to attach to, started if none answers")
    p.add_argument(
        "--threads", type=int, default=1,
        help="torch threads (and XLA's, for SBX: 1 or its own); 1 is fastest for these small networks on a 2-core machine (0: the libraries' choice)",
    )
    p.add_argument("--time-budget-min", type=float, default=None, help="stop training after this many minutes (default: the recipe's)")
    p.add_argument(
        "--optimize", type=int, default=0, metavar="N",
        help="instead of one run, a hyperparameter search of N trials (optuna, median pruning; each trial is --timesteps or --time-budget-min long)",
    )
    p.add_argument("--study-name", default=None, help="optuna study name of --optimize (default: wmr-RECIPE)")
    p.add_argument("--storage", default=None, help="optuna storage URL of --optimize, e.g. sqlite:///study.db, to continue a study")
    p.add_argument("--no-benchmark", action="store_true", help="no closing benchmark")
    p.add_argument("--no-plots", action="store_true", help="no PNGs from the closing benchmark")
    p.add_argument("--no-progress", action="store_true", help="no progress bars")
    return p


def main(argv: list[str] | None = None) -> int:
    """Trains, saves, evaluates and benchmarks as the arguments say; returns the exit code."""
    args = parser().parse_args(argv)
    if args.list_recipes:
        print(recipes.listing())
        return 0
    try:
        st = resolve_settings(args)
    except ValueError as e:
        print(f"wmr-train: {e}", file=sys.stderr)
        return 2
    if args.optimize and (args.resume is not None or (args.timesteps is None and args.time_budget_min is None)):
        why = "does not resume a model" if args.resume is not None else "needs each trial's length: --timesteps or --time-budget-min"
        print(f"wmr-train: --optimize {why}", file=sys.stderr)
        return 2
    if args.threads:
        import torch

        torch.set_num_threads(args.threads)
        if args.threads == 1 and st.algo in SBX_ALGOS:
            single_threaded_xla()
    if args.optimize:
        from .optimize import run as optimize

        return optimize(args, st, args.optimize)
    out: Path = args.out
    out.mkdir(parents=True, exist_ok=True)
    try:
        env = make_vec_env(st.env_id, st.num_envs, st.config, seed=args.seed, backend=args.backend, server_name=args.server_name)
    except (ValueError, WmrError) as e:
        print(f"wmr-train: the training env refused the task config: {e}", file=sys.stderr)
        return 2
    config = served_config(env)
    # a resumed run's episodes go to a file of their own (SB3's load_results reads them all)
    resumed_at = (st.previous or {}).get("timesteps", st.resume.stem if st.resume else "")
    monitor = out / ("monitor.csv" if st.resume is None else f"resumed-{resumed_at}.monitor.csv")
    env = monitored(env, monitor)
    if st.normalize is not None:  # outside the Monitor, which keeps the env's own returns
        if st.resume is not None:
            env = normalize.resume(env, st.resume, st.normalize)
        else:
            env = normalize.wrap(env, st.normalize, gamma=float(st.hyper.get("gamma", 0.99)))
    eval_env = EpisodeVectorEnv(min(st.eval_episodes, 64), backend=args.backend, server_name=args.server_name, **config)
    try:
        code = _train(args, st, env, eval_env, config, out)
    finally:
        env.close()
        eval_env.close()
    if code is not None:
        return code
    if args.no_benchmark:
        return 0
    try:
        return _closing_benchmark(args, st, out, config)
    except KeyboardInterrupt:
        print(f"wmr-train: interrupted during the closing benchmark; the model is saved in {out / 'model.zip'}", file=sys.stderr)
        return 130


def _train(args: argparse.Namespace, st: Settings, env: Any, eval_env: EpisodeVectorEnv, config: dict[str, Any], out: Path) -> int | None:
    """Trains and saves model and records; the exit code when a signal stopped it, else None."""
    if st.resume is not None:
        model = load_model(st.algo, str(st.resume), env, hyper=st.overrides)
        buffer = records.replay_buffer_path(st.resume)
        note = ""
        if hasattr(model, "replay_buffer") and buffer.is_file():
            model.load_replay_buffer(str(buffer))
            rb = model.replay_buffer
            note = f" with its replay buffer of {rb.size() * rb.n_envs} transitions"
        print(f"wmr-train: resuming {st.resume} at {model.num_timesteps} steps{note}", flush=True)
    else:
        model = make_model(st.algo, env, seed=args.seed, hyper=st.hyper)
    previous_wall = float((st.previous or {}).get("wall_time_s", 0.0))
    bench_kw = {k: config[k] for k in ("control_period", "tau", "reference", "start_half_width")}
    eval_suite = build_suite(st.eval_suite, episodes=st.eval_episodes, seed=args.seed + 1, **bench_kw)
    t0 = time.perf_counter()
    stop = StopOnSignal()

    def make_record(interrupted: str | None = None) -> dict[str, Any]:
        return records.make(
            recipe=st.recipe, algo=st.algo, env_id=st.env_id, timesteps=model.num_timesteps,
            wall_time_s=time.perf_counter() - t0, seed=args.seed, num_envs=st.num_envs, config=config,
            hyper=st.hyper, evaluations=ev.rows, previous=st.previous,
            resumed_from=None if st.resume is None else str(st.resume), interrupted=interrupted,
            normalize=st.normalize,
        )

    bar = ProgressBar(st.timesteps, enabled=not args.no_progress)
    ev = SuiteEval(
        eval_suite, eval_env, every=st.eval_every, v_max=config["v_max"], w_max=config["w_max"],
        tolerance_cm=st.tolerance_cm, tolerance_deg=st.tolerance_deg,
        log_path=out / "evaluations.csv", best_path=out / "best_model", progress=bar, wall_offset=previous_wall,
        on_best=lambda path: records.write(path, make_record()),  # the best model's record says when it was
    )

    off_policy = hasattr(model, "replay_buffer")
    callbacks: list[Any] = [stop, bar, ev]
    if args.save_freq:
        callbacks.append(RecordedCheckpoint(args.save_freq, st.num_envs, out / "checkpoints", make_record, save_replay_buffer=off_policy))
    if st.time_budget_min:
        callbacks.append(TimeBudget(st.time_budget_min * 60.0))
    with stop:
        print(
            f"wmr-train: training {st.algo.upper()} (recipe {st.recipe}) for {st.timesteps} steps on {st.num_envs} envs "
            f"of {st.env_id} into {out}/; Ctrl-C saves and stops",
            flush=True,
        )
        model.learn(st.timesteps, callback=callbacks, reset_num_timesteps=st.resume is None, tb_log_name=st.recipe)
        if not stop.stopped and (not ev.rows or ev.rows[-1]["timesteps"] != model.num_timesteps):
            ev.evaluate()  # the final model is evaluated too (and may be the best)
        model.save(str(out / "model"))
        normalize.save(model, out / "model.zip")
        if off_policy:
            model.save_replay_buffer(str(records.replay_buffer_path(out / "model.zip")))
        record = make_record(stop.name or None)
        records.write(out / "model.zip", record)
    if stop.stopped:
        print(f"wmr-train: interrupted by {stop.name} at {model.num_timesteps} steps; saved {out / 'model.zip'}", flush=True)
        return stop.exit_code
    run = record["runs"][-1]
    steps = model.num_timesteps - int((st.previous or {}).get("timesteps", 0))
    total = f" ({record['timesteps']} in all, {record['wall_time_s']:.1f} s)" if st.previous else ""
    print(
        f"trained {st.algo.upper()} for {steps} timesteps in {run['wall_time_s']:.1f} s{total} "
        f"({steps / max(run['wall_time_s'], 1e-9):.0f} steps/s, {st.num_envs} envs); saved {out / 'model.zip'}"
    )
    return None



def _closing_benchmark(args: argparse.Namespace, st: Settings, out: Path, config: dict[str, Any]) -> int:
    """The benchmark table of the trained (and best) model beside PI and STC on ``random``."""
    policies = []
    for name, tag in (("model", "final"), ("best_model", "best")):
        if (out / f"{name}.zip").exists():
            # a model trained with normalize is resolved with its saved statistics applied
            p = resolve(str(out / f"{name}.zip"), seed=args.seed)
            p.name = f"{st.algo}-{tag}"
            policies.append(p)
    policies += [resolve("pi"), resolve("stc")]
    bench_kw = {k: config[k] for k in ("control_period", "tau", "reference", "start_half_width")}
    suite = build_suite(st.eval_suite, episodes=st.benchmark_episodes, seed=args.seed, **bench_kw)
    bench = run_benchmark(
        [suite], policies, tolerance_cm=st.tolerance_cm, tolerance_deg=st.tolerance_deg, seed=args.seed,
        backend=args.backend, server_name=args.server_name, progress=not args.no_progress,
    )
    print(bench.report())
    write_outputs(bench, out / "benchmark", plots=not args.no_plots)
    print(f"benchmark files in {out / 'benchmark'}/")
    return 0
