"""Regenerates ``docs/results.md`` and its figures: every shipped pretrained model beside PI
and STC on the same episodes, and the learning curves of their training runs.

Run from the repo root after ``bash scripts/venv.sh``::

    .venv/bin/python scripts/results.py [--episodes 200] [--seed 2026]

For each suite (``random``, ``random-constant``, ``sinusoids``, ``noise``) every policy runs
the same seeded episodes (so the comparison is one of policies, not of discretisations). A
model runs at the control period of its training record, PI and STC at each of the models'
periods. The seed differs from the training seed (0) and the model-selection seed (1) of
``scripts/pretrain.sh``. Success is counted at 5 cm / 5 deg and at 1 cm / 1 deg from the same
episodes. Writes ``docs/results.md``, ``docs/figures/learning-<name>.png`` and the benchmark's
``episodes.csv`` per suite under ``out/results/``.
"""

from __future__ import annotations

import argparse
import math
import sys
from pathlib import Path
from typing import Any

import numpy as np

from wmr_gym import pretrained
from wmr_gym.benchmark.policies import assign_control_periods, resolve
from wmr_gym.benchmark.records import write_csv
from wmr_gym.benchmark.run import run_benchmark
from wmr_gym.benchmark.suites import build_suite

ROOT = Path(__file__).resolve().parent.parent
SUITES = ("random", "random-constant", "sinusoids", "noise")
TOLERANCES = ((5.0, 5.0), (1.0, 1.0))


def _stats(records: list[dict[str, Any]]) -> dict[str, float]:
    centre = np.array([r["final_centre_error_m"] for r in records]) * 100.0
    orient = np.abs(np.array([r["final_orientation_error_deg"] for r in records]))
    out: dict[str, float] = {}
    for cm, deg in TOLERANCES:
        out[f"ok{cm:g}"] = float(np.mean((centre < cm) & (orient < deg)))
    out.update(
        centre_med=float(np.median(centre)), centre_p95=float(np.percentile(centre, 95)),
        orient_med=float(np.median(orient)), orient_p95=float(np.percentile(orient, 95)),
        effort=float(np.mean([r["control_effort"] for r in records])),
        ret=float(np.mean([r["return"] for r in records])),
        left=float(sum(r["left_arena"] for r in records)),
    )
    return out


def _table(rows: list[tuple[str, dict[str, float]]]) -> list[str]:
    head = ("| policy | ok 5 cm/5 deg | ok 1 cm/1 deg | centre cm median | p95 | orient deg median | p95 "
            "| effort | return | left arena |")
    lines = [head, "|" + "---|" * 10]
    for name, s in rows:
        lines.append(
            f"| {name} | {100 * s['ok5']:.1f} % | {100 * s['ok1']:.1f} % | {s['centre_med']:.3g} | {s['centre_p95']:.3g} "
            f"| {s['orient_med']:.3g} | {s['orient_p95']:.3g} | {s['effort']:.3g} | {s['ret']:.1f} | {s['left']:.0f} |"
        )
    return lines


def _evaluations(name: str, record: dict[str, Any]) -> list[dict[str, Any]]:
    """The whole training run's evaluations (``NAME.evaluations.csv`` beside the model), else
    those in the model's record (up to when it was saved)."""
    import csv

    path = pretrained.DIRECTORY / f"{name}.evaluations.csv"
    if not path.is_file():
        return list(record.get("evaluations") or [])
    with path.open(newline="") as f:
        return [{k: float(v) for k, v in row.items()} for row in csv.DictReader(f)]


def _time_to(rows: list[dict[str, Any]], rate: float) -> str:
    """Wall time of the first evaluation at `rate` or more, else "not reached"."""
    hit = next((r for r in rows if r["success_rate"] >= rate), None)
    return "not reached" if hit is None else f"{hit['wall_s'] / 60:.1f} min ({hit['timesteps'] / 1000:.0f}k steps)"


def _cpu() -> str:
    """The CPU model of this machine, and its core count."""
    import os

    try:
        names = [ln.split(":", 1)[1].strip() for ln in Path("/proc/cpuinfo").read_text().splitlines() if ln.startswith("model name")]
    except OSError:
        names = []
    return f"{names[0] if names else 'unknown CPU'}, {os.cpu_count()} cores"


def _learning_curve(name: str, record: dict[str, Any], out: Path) -> Path:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from wmr_gym.train import recipes

    ev = recipes.load(str(record.get("recipe"))).eval
    tol = f"{ev.get('tolerance_cm', 5):g} cm / {ev.get('tolerance_deg', 5):g} deg"
    rows = _evaluations(name, record)
    steps = [r["timesteps"] for r in rows]
    wall = [r["wall_s"] / 60.0 for r in rows]
    succ = [100.0 * r["success_rate"] for r in rows]
    ret = [r.get("mean_return", math.nan) for r in rows]
    fig, ax = plt.subplots(2, 2, figsize=(10, 6), constrained_layout=True)
    for col, (x, label) in enumerate(((steps, "env steps"), (wall, "wall time, min (2 cores)"))):
        ax[0, col].plot(x, succ, marker="o")
        ax[0, col].set_ylabel(f"success at {tol}, %")
        ax[0, col].set_ylim(-2, 102)
        ax[1, col].plot(x, ret, marker="o", color="tab:orange")
        ax[1, col].set_ylabel("mean return")
        for r in (0, 1):
            ax[r, col].set_xlabel(label)
            ax[r, col].grid(alpha=0.3)
    saved = record.get("timesteps")
    for a in ax[:, 0]:
        a.axvline(saved, color="grey", ls=":", lw=1)  # where the shipped (best) model was saved
    fig.suptitle(f"pretrained:{name}: recipe {record.get('recipe')}, evaluations on its {ev.get('suite', 'random')} suite "
                 f"(seed {record.get('seed', 0) + 1}); dotted: the shipped model")
    path = out / f"learning-{name}.png"
    fig.savefig(path, dpi=90)
    plt.close(fig)
    return path


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--episodes", type=int, default=200, help="episodes per suite")
    p.add_argument("--seed", type=int, default=2026, help="seed of the benchmark episodes")
    p.add_argument("--backend", choices=["server", "local"], default="server")
    args = p.parse_args(argv)
    names = pretrained.list()
    if not names:
        print("results: no pretrained models shipped; run scripts/pretrain.sh first", file=sys.stderr)
        return 1
    figures = ROOT / "docs" / "figures"
    figures.mkdir(parents=True, exist_ok=True)
    records = {n: pretrained.record(n) for n in names}
    periods = sorted({float(r["config"]["control_period"]) for r in records.values()})
    period = periods[0]
    policies = [resolve(f"pretrained:{n}", seed=args.seed) for n in names] + [resolve("pi"), resolve("stc")]
    # each model at its record's period; PI and STC once at each of those periods
    policies = assign_control_periods(policies, None)
    shown = " and ".join(f"{p * 1000:g}" for p in periods)
    lines = [
        "# Results: learned policies beside PI and STC",
        "",
        "Regenerated by `.venv/bin/python scripts/results.py` "
        f"(`--episodes {args.episodes} --seed {args.seed}`); the models by `bash scripts/pretrain.sh`.",
        "",
        f"Every policy runs the same {args.episodes} seeded episodes of each suite (seed {args.seed}: neither the",
        "training seed 0 nor the model-selection seed 1), each model at the control period it was trained at",
        f"({shown} ms; PI and STC at each of them, `pi@50ms` ...), tau 30 s,",
        "starts uniform in [-5, 5]^2 m with any heading, goal at the origin with any heading. Success: final",
        "centre error and |orientation error| below the tolerance at t = tau. Effort: integral of v^2 + w^2",
        "over [0, tau]. Return: the sum of the rewards the env served (each policy in its own session",
        "config, so a residual model's return includes its own reward terms).",
        "",
        "## Training runs",
        "",
        "The shipped model of each run is its best evaluation (on the recipe's evaluation suite, seed 1);",
        "the run itself went on to the recipe's 20-minute budget (the learning curves show all of it).",
        "",
        "Time to 50 % and to 90 %: the first evaluation at that success (at the recipe's evaluation",
        "tolerance) and its wall time; steps/s: the whole run's env steps over its wall time. The runs were",
        "timed on the machine that made `results.md`: " + _cpu() + ".",
        "",
        "| model | recipe | algorithm | env steps of the model | its wall time | seed | run: evaluations "
        "| time to 50 % | time to 90 % | steps/s |",
        "|---|---|---|---|---|---|---|---|---|---|",
    ]
    for n, r in records.items():
        rows = _evaluations(n, r)
        rate = rows[-1]["timesteps"] / max(rows[-1]["wall_s"], 1e-9) if rows else math.nan
        lines.append(
            f"| pretrained:{n} | {r.get('recipe')} | {str(r.get('algo')).upper()} | {r.get('timesteps')} "
            f"| {r.get('wall_time_s', 0) / 60:.1f} min | {r.get('seed')} | {len(rows)} "
            f"| {_time_to(rows, 0.5)} | {_time_to(rows, 0.9)} | {rate:.0f} |"
        )
    lines.append("")
    for n, r in records.items():
        path = _learning_curve(n, r, figures)
        lines += [f"![learning curve of pretrained:{n}](figures/{path.name})", ""]
    for suite_name in SUITES:
        suite = build_suite(suite_name, episodes=args.episodes, seed=args.seed, control_period=period)
        bench = run_benchmark([suite], policies, seed=args.seed, backend=args.backend, progress=True)
        out = ROOT / "out" / "results" / suite_name
        out.mkdir(parents=True, exist_ok=True)
        write_csv(out / "episodes.csv", bench.records)
        rows = [(pol.name, _stats(bench.records_of(suite_name, pol.name))) for pol in policies]
        lines += [f"## Suite `{suite_name}`", "", suite.description + ".", "", *_table(rows), ""]
        print("\n".join(lines[-len(rows) - 2:]), flush=True)
    (ROOT / "docs" / "results.md").write_text("\n".join(lines) + "\n", encoding="utf-8")
    print(f"wrote {ROOT / 'docs' / 'results.md'}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
