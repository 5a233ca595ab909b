"""``wmr-train --optimize N``: a hyperparameter search over a recipe with optuna, RL Zoo style.

Each of the N trials draws the algorithm's hyperparameters (:mod:`.samplers`) over the recipe's
(keys given with ``--hyper`` stay as given), trains them for ``--timesteps`` steps or ``--time-budget-min`` minutes (one of them is required:
the recipe's own length is a full run, not a trial), and evaluates every ``eval_every`` steps on
the run's fixed evaluation suite (seed + 1, the same episodes for every trial). Each evaluation
reports its score to optuna, whose median pruner stops a trial scoring below the median of the
earlier trials at the same step (after 5 trials and the first third of a trial's evaluations).
The score is the success rate, ties broken by a lower median centre error. The sampler is TPE,
seeded by ``--seed``.

Writes into ``--out``: ``trial-N/`` per trial (``evaluations.csv``, ``monitor.csv``, and for a
trial that was not pruned its ``model.zip`` with record and statistics), ``trials.csv`` (number,
state, score, steps, wall time, parameters) and ``best.json`` (the best trial's parameters,
score and the ``--hyper`` flags that train it). ``--storage`` (an optuna URL, e.g.
``sqlite:///study.db``) with ``--study-name`` continues a study across runs.
"""

from __future__ import annotations

import argparse
import csv
import json
import time
from pathlib import Path
from typing import Any

from stable_baselines3.common.callbacks import BaseCallback

from ..benchmark.runner import EpisodeVectorEnv
from ..benchmark.suites import build_suite
from . import normalize
from . import record as records
from .algos import make_model
from .callbacks import SuiteEval, TimeBudget
from .envs import make_vec_env, monitored, served_config
from .samplers import merged, sample
from .settings import Settings

#: Trials the pruner lets finish before it compares, and the share of a trial's evaluations it
#: waits for.
PRUNER_STARTUP_TRIALS = 5
PRUNER_WARMUP_SHARE = 1 / 3


def score(row: dict[str, Any]) -> float:
    """An evaluation's score: its success rate, less a tie-breaker below one episode's share
    (the median centre error, capped at 5 m, times 1e-5 per cm)."""
    return float(row["success_rate"]) - 1e-5 * min(float(row["centre_cm_median"]), 500.0)


class _Report(BaseCallback):
    """Reports each new evaluation of `ev` to the trial; stops training when optuna prunes."""

    def __init__(self, trial: Any, ev: SuiteEval) -> None:
        super().__init__()
        self.trial, self.ev, self.pruned, self._seen = trial, ev, False, 0

    def _on_step(self) -> bool:
        if len(self.ev.rows) > self._seen:
            self._seen = len(self.ev.rows)
            row = self.ev.rows[-1]
            self.trial.report(score(row), step=int(row["timesteps"]))
            if self.trial.should_prune():
                self.pruned = True
                return False
        return True


def _run_trial(trial: Any, args: argparse.Namespace, st: Settings, out: Path) -> tuple[float, dict[str, Any]]:
    """Trains one trial; its last evaluation's score and row (``optuna.TrialPruned`` if pruned)."""
    import optuna

    hyper = {**merged(st.hyper, sample(trial, st.algo, st.num_envs)), **st.overrides}  # --hyper keys stay fixed
    tdir = out / f"trial-{trial.number}"
    tdir.mkdir(parents=True, exist_ok=True)
    env = make_vec_env(st.env_id, st.num_envs, st.config, seed=args.seed, backend=args.backend, server_name=args.server_name)
    config = served_config(env)
    env = monitored(env, tdir / "monitor.csv")
    if st.normalize is not None:
        env = normalize.wrap(env, st.normalize, gamma=float(hyper.get("gamma", 0.99)))
    eval_env = EpisodeVectorEnv(min(st.eval_episodes, 64), backend=args.backend, server_name=args.server_name, **config)
    t0 = time.perf_counter()
    try:
        model = make_model(st.algo, env, seed=args.seed, hyper=hyper)
        bench_kw = {k: config[k] for k in ("control_period", "tau", "reference", "start_half_width")}
        suite = build_suite(st.eval_suite, episodes=st.eval_episodes, seed=args.seed + 1, **bench_kw)
        ev = SuiteEval(
            suite, eval_env, every=st.eval_every, v_max=config["v_max"], w_max=config["w_max"],
            tolerance_cm=st.tolerance_cm, tolerance_deg=st.tolerance_deg,
            log_path=tdir / "evaluations.csv", best_path=tdir / "best_model",
        )
        report = _Report(trial, ev)
        callbacks: list[Any] = [ev, report]
        if args.time_budget_min:
            callbacks.append(TimeBudget(args.time_budget_min * 60.0))
        model.learn(st.timesteps, callback=callbacks, tb_log_name=f"{st.recipe}-trial-{trial.number}")
        trial.set_user_attr("timesteps", int(model.num_timesteps))
        trial.set_user_attr("wall_time_s", round(time.perf_counter() - t0, 1))
        if report.pruned:
            raise optuna.TrialPruned()
        if not ev.rows or ev.rows[-1]["timesteps"] != model.num_timesteps:
            ev.evaluate()
        model.save(str(tdir / "model"))
        normalize.save(model, tdir / "model.zip")
        records.write(tdir / "model.zip", records.make(
            recipe=st.recipe, algo=st.algo, env_id=st.env_id, timesteps=model.num_timesteps,
            wall_time_s=time.perf_counter() - t0, seed=args.seed, num_envs=st.num_envs, config=config,
            hyper=hyper, evaluations=ev.rows, normalize=st.normalize,
        ))
    finally:
        env.close()
        eval_env.close()
    row = ev.rows[-1]
    trial.set_user_attr("success_rate", row["success_rate"])
    trial.set_user_attr("centre_cm_median", row["centre_cm_median"])
    return score(row), hyper


def run(args: argparse.Namespace, st: Settings, n_trials: int) -> int:
    """Runs the study; writes ``trials.csv`` and ``best.json``; returns the exit code."""
    import optuna

    optuna.logging.set_verbosity(optuna.logging.WARNING)
    out: Path = args.out
    out.mkdir(parents=True, exist_ok=True)
    pruner = optuna.pruners.MedianPruner(
        n_startup_trials=PRUNER_STARTUP_TRIALS,
        # a trial cut by time alone has no known length: it is compared from its first evaluation
        n_warmup_steps=int(PRUNER_WARMUP_SHARE * st.timesteps) if args.timesteps else 0,
    )
    study = optuna.create_study(
        study_name=args.study_name or f"wmr-{st.recipe}", storage=args.storage, load_if_exists=args.storage is not None,
        direction="maximize", sampler=optuna.samplers.TPESampler(seed=args.seed), pruner=pruner,
    )
    def objective(trial: Any) -> float:
        value, hyper = _run_trial(trial, args, st, out)
        trial.set_user_attr("hyper", hyper)
        return value

    def say(study: Any, trial: Any) -> None:
        value = "-" if trial.value is None else f"{trial.value:.4f}"
        print(f"wmr-train: trial {trial.number} {trial.state.name.lower()} score {value} "
              f"at {trial.user_attrs.get('timesteps', '?')} steps; {json.dumps(trial.params)}", flush=True)

    print(f"wmr-train: optimizing {st.algo.upper()} (recipe {st.recipe}): {n_trials} trials of {st.timesteps} steps"
          f"{f' or {args.time_budget_min} min' if args.time_budget_min else ''} into {out}/", flush=True)
    study.optimize(objective, n_trials=n_trials, callbacks=[say])
    _write_trials(study, out / "trials.csv")
    done = [t for t in study.trials if t.state == optuna.trial.TrialState.COMPLETE]
    if not done:
        print("wmr-train: no trial completed (all pruned or failed)")
        return 1
    best = study.best_trial
    hyper = best.user_attrs.get("hyper", {})
    flags = [f'--hyper "{k}={v!r}"' for k, v in hyper.items() if k != "policy"]
    (out / "best.json").write_text(json.dumps(
        {"trial": best.number, "score": best.value, "params": best.params, "hyper": hyper, "flags": " ".join(flags)},
        indent=1, default=str) + "\n", encoding="utf-8")
    print(f"best trial {best.number}: score {best.value:.4f}, {json.dumps(best.params)}; model in {out / f'trial-{best.number}'}/, "
          f"hyperparameters in {out / 'best.json'}")
    return 0


def _write_trials(study: Any, path: Path) -> None:
    keys = sorted({k for t in study.trials for k in t.params})
    with path.open("w", newline="") as f:
        w = csv.writer(f)
        w.writerow(["number", "state", "score", "timesteps", "wall_time_s", *keys])
        for t in study.trials:
            w.writerow([t.number, t.state.name, t.value, t.user_attrs.get("timesteps"), t.user_attrs.get("wall_time_s"),
                        *(t.params.get(k) for k in keys)])
