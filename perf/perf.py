"""wmr-gym against the usual alternatives, side by side in one run.

    python perf/perf.py [--quick] [--out DIR] [--markdown FILE]
    python perf/perf.py --targets [--runs 3] [--markdown FILE]

Measures env-steps/s and per-call latency p50/p99 of the pure-Python reference env (raw and via
gym.make), its NumPy VectorEnv, gymnasium AsyncVectorEnv and SB3 SubprocVecEnv over it, envpool
Pendulum-v1, and wmr-gym's raw session, gym.make env, make_vec and SB3 VecEnv; reads the floors
from ``wmr-server bench``; measures server CPU idle and with a sleeping client; and times SB3 PPO
training on each. Anything missing (wmr_gym not importable yet, envpool, the server binary) gives
"not available" rows. Prints the table with ratios and the target checks, writes
``perf.json`` and ``perf.png`` to DIR (default ``perf/results``). About 5 minutes
(``--quick``: under 2).

``--targets`` measures only the rows the targets compare (pure Python, NumPy, raw session,
gym.make, make_vec with and without the reference entries, the bare round trip), ``--runs``
times over, and reports each target's ratio per run and the median over runs. ``--markdown FILE``
puts the table and the targets, as Markdown, between the generated-section markers of FILE
(``docs/performance.md`` is updated this way; the rest of the file is left as it is).

Run it on an otherwise idle machine: on 2 cores any other load (a build, a test run) lowers and
scatters every figure; the header prints the load average at start and end.
"""

from __future__ import annotations

import argparse
import datetime as dt
import os
import platform
import statistics
import sys
import time
import warnings
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))

import floors  # noqa: E402
import native  # noqa: E402
import report  # noqa: E402
import server_cpu  # noqa: E402
import subjects as subj  # noqa: E402
import timing  # noqa: E402
import training  # noqa: E402

NS = [1, 8, 64, 256, 1024, 4096]
ENVPOOL_NS = [1, 64, 1024]
PAR_N = 8


def machine() -> dict:
    """What the figures were measured on."""
    model = "?"
    try:
        for line in open("/proc/cpuinfo"):
            if line.startswith("model name"):
                model = line.split(":", 1)[1].strip()
                break
        mem = next(l for l in open("/proc/meminfo") if l.startswith("MemTotal")).split()[1]
        mem_gib = int(mem) / 2**20
    except (OSError, StopIteration):
        mem_gib = None
    versions = {}
    for mod in ("numpy", "gymnasium", "stable_baselines3", "torch", "envpool", "wmr_gym"):
        try:
            versions[mod] = __import__(mod).__version__
        except Exception:  # noqa: BLE001
            versions[mod] = None
    return {
        "date": dt.datetime.now().astimezone().isoformat(timespec="seconds"),
        "cpu": model,
        "cores": os.cpu_count(),
        "mem_gib": mem_gib,
        "platform": platform.platform(),
        "python": platform.python_version(),
        "openblas_coretype": os.environ.get("OPENBLAS_CORETYPE"),
        "load_average_at_start": os.getloadavg(),
        "versions": versions,
    }


def plan(quick: bool) -> list[tuple[subj.Subject, str | None]]:
    """Every subject in run order, each with why it cannot run (None: it can). Multi-process
    gymnasium envs fork before torch is imported; SB3 rows come last."""
    why_wmr = native.availability()
    why_pool = subj.envpool_available()
    rows = [(s, None) for s in subj.reference_subjects(NS, PAR_N)]
    rows += [(s, why_pool) for s in subj.envpool_subjects(ENVPOOL_NS)]
    wmr = native.subjects(NS)
    rows += [(s, why_wmr) for s in wmr if s.group != "wmr_sb3"]
    rows += [(s, None) for s in subj.sb3_subjects(PAR_N)]
    rows += [(s, why_wmr) for s in wmr if s.group == "wmr_sb3"]
    return rows


#: Rows that need the wmr-gym server; once one of them cannot reach it, the rest are skipped
#: (each would wait for a server start again).
SERVED_GROUPS = {"wmr_raw", "wmr_make", "wmr_vec", "wmr_sb3"}


def _server_failure(e: BaseException) -> bool:
    return "Server" in type(e).__name__ or isinstance(e, TimeoutError)


def run_subjects(plan_rows, budget: timing.Budget) -> tuple[dict[str, dict], str | None]:
    """Measures every runnable row; returns the rows and why the server was unreachable (or None)."""
    from tqdm import tqdm

    out: dict[str, dict] = {}
    served_down: str | None = None
    bar = tqdm(plan_rows, desc="step throughput", unit="row", file=sys.stderr)
    for s, why in bar:
        bar.set_postfix_str(f"{s.label} N={s.n}"[:50])
        row = {"label": s.label, "group": s.group, "n": s.n}
        if why is None and served_down is not None and s.group in SERVED_GROUPS:
            why = served_down
        if why is not None:
            row["reason"] = why
        else:
            close = None
            try:
                step, close = s.factory()
                row.update(timing.measure(step, s.n, budget).as_dict())
            except Exception as e:  # noqa: BLE001 - one failing runner must not sink the run
                row["reason"] = f"{type(e).__name__}: {e}"
                if s.group in SERVED_GROUPS and _server_failure(e):
                    served_down = row["reason"]
            finally:
                if close is not None:
                    try:
                        close()
                    except Exception:  # noqa: BLE001
                        pass
        out[s.key] = row
    return out, served_down


def add_floors(rows: dict[str, dict], fl: dict) -> None:
    labels = {
        "round_trip": "floor: bare iceoryx2 round trip",
        "in_process": "floor: in-process step",
        "round_trip_4_slots": "the same echo, 4 client slots",
    }
    for kind, label in labels.items():
        f = (fl.get("floors") or {}).get(kind)
        row = {"label": label, "group": "floor", "n": 1}
        if f:
            row.update({"steps_per_s": f["steps_per_s"], "p50_us": f["p50_us"], "p99_us": None})
        else:
            row["reason"] = fl.get("reason", "not in the bench output")
        rows[f"floor_{kind}"] = row


#: The rows the targets compare (see ``report.targets``).
TARGET_ROWS = {
    "pure_raw", "pure_make", "numpy_1024", "numpy_4096", "numpy_noref_1024", "numpy_noref_4096",
    "wmr_raw_1", "wmr_make", "wmr_vec_1024", "wmr_vec_4096", "wmr_vec_noref_1024", "wmr_vec_noref_4096",
}


#: Slices of the raw one-env row in ``--targets``, each between two echo floors.
RAW_SLICES = 4


def run_bounded(bounded, budget: timing.Budget, quick: bool) -> tuple[dict[str, dict], dict]:
    """The raw one-env row in `RAW_SLICES` slices with ``wmr-server bench --echo-only`` between
    them and on both sides, and the floors: those echoes with one whole bench run before them
    (``floors.bracket``). The row's p50 is the median of its slices' and its rate their mean.
    Why: on a machine whose speed moves from one second to the next, a floor taken a minute
    away from the row it bounds says more about the machine than about the client."""
    whole = floors.run(quick=quick)
    if not whole.get("available"):
        rows, _ = run_subjects(bounded, budget)
        return rows, whole
    part = timing.Budget(budget.warmup_s, budget.window_s, max(1, -(-budget.windows // RAW_SLICES)))
    echoes, slices = [floors.run(quick=quick, echo_only=True)], []
    for _ in range(RAW_SLICES):
        rows, _ = run_subjects(bounded, part)
        slices.append(rows)
        echoes.append(floors.run(quick=quick, echo_only=True))
    out = {}
    for key in slices[0]:
        got = [s[key] for s in slices if s[key].get("p50_us") is not None]
        row = dict(slices[0][key])
        if len(got) == len(slices):
            row["p50_us"] = statistics.median(r["p50_us"] for r in got)
            row["steps_per_s"] = statistics.fmean(r["steps_per_s"] for r in got)
            row["p99_us"] = max(r["p99_us"] for r in got)
            row["slices_p50_us"] = [r["p50_us"] for r in got]
        out[key] = row
    return out, floors.bracket(whole, *echoes)


def run_targets(runs: int, quick: bool, budget: timing.Budget) -> tuple[list[dict[str, dict]], list[list[dict]]]:
    """The target rows and the floors, measured `runs` times; each run's rows and targets (the
    raw one-env row and its floors interleaved, see ``run_bounded``)."""
    rows_per_run, targets_per_run = [], []
    chosen = [(s, why) for s, why in plan(quick) if s.key in TARGET_ROWS]
    bounded = [c for c in chosen if c[0].key == "wmr_raw_1"]
    rest = [c for c in chosen if c[0].key != "wmr_raw_1"]
    for r in range(runs):
        print(f"  targets: run {r + 1} of {runs} ...", file=sys.stderr)
        rows, _ = run_subjects(rest, budget)
        raw, fl = run_bounded(bounded, budget, quick)
        rows.update(raw)
        add_floors(rows, fl)
        report.add_ratios(rows)
        rows_per_run.append(rows)
        targets_per_run.append(report.targets(rows, None))
    return rows_per_run, targets_per_run


def targets_main(args, meta: dict, budget: timing.Budget, t0: float) -> int:
    """``--targets``: the target rows `args.runs` times, per-run ratios and their medians."""
    rows_per_run, ts_per_run = run_targets(args.runs, args.quick, budget)
    med = report.median_targets(ts_per_run)
    args.out.mkdir(parents=True, exist_ok=True)
    js = args.out / "targets.json"
    report.write_json({"machine": meta, "quick": args.quick, "runs": rows_per_run, "targets_per_run": ts_per_run,
                       "median_targets": med, "elapsed_s": time.monotonic() - t0}, js)
    print(f"\nwmr-gym targets, {meta['date']}, {meta['cpu']}, {meta['cores']} cores, {args.runs} runs, "
          f"load average at start {meta['load_average_at_start'][0]:.2f}, at end {os.getloadavg()[0]:.2f}\n")
    print(report.table(rows_per_run[-1]))
    print("\ntargets (value per run; median):")
    print(report.median_targets_text(ts_per_run, med))
    if args.markdown:
        report.write_markdown(args.markdown, report.markdown(meta, rows_per_run[-1], med, ts_per_run))
        print(f"\nwrote {args.markdown}")
    print(f"wrote {js}")
    return 0


def run_training(quick: bool, served_down: str | None) -> dict[str, dict]:
    why_wmr = native.availability() or served_down
    rollouts = 1 if quick else 4
    out = {}
    for key, (label, make) in training.configurations(PAR_N).items():
        print(f"  training: {label} ({rollouts} rollouts of {training.N_STEPS * PAR_N} steps) ...", file=sys.stderr)
        if key == "ppo_wmr" and why_wmr is not None:
            out[key] = {"label": label, "reason": why_wmr}
            continue
        try:
            out[key] = {"label": label, **training.train(make, rollouts)}
        except Exception as e:  # noqa: BLE001
            out[key] = {"label": label, "reason": f"{type(e).__name__}: {e}"}
    return out


def training_text(tr: dict[str, dict]) -> str:
    ours = (tr.get("ppo_wmr") or {}).get("steps_per_s")
    lines = [f"{'PPO, N = 8':<34} {'steps/s':>9} {'env share':>10} {'wmr-gym x':>10}"]
    for r in tr.values():
        if "steps_per_s" not in r:
            lines.append(f"{r['label']:<34} not available: {report.short(r['reason'])}")
            continue
        x = f"{ours / r['steps_per_s']:.2f}" if ours else "-"
        lines.append(f"{r['label']:<34} {r['steps_per_s']:>9,.0f} {100 * r['env_share']:>9.1f}% {x:>10}")
    return "\n".join(lines)


def cpu_text(cpu: dict) -> str:
    if not cpu.get("available"):
        return f"server CPU: not available ({report.short(cpu.get('reason'), 90)})"
    return (
        f"server CPU (% of one core over {cpu['window_s']:.0f} s): idle {cpu['idle_pct']:.2f}%, "
        f"client sleeping {1e3 * cpu['client_sleep_s']:.0f} ms between steps {cpu['sleeping_client_pct']:.2f}%, "
        f"client stepping flat out {cpu['busy_client_pct']:.1f}%"
    )


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--quick", action="store_true", help="short windows and one PPO rollout (~2 min)")
    ap.add_argument("--out", type=Path, default=Path(__file__).resolve().parent / "results")
    ap.add_argument("--backend", choices=["server", "local"], default="server",
                    help="wmr-gym rows on the server (default) or in-process (transport cost)")
    ap.add_argument("--targets", action="store_true", help="only the rows the targets compare, --runs times")
    ap.add_argument("--runs", type=int, default=3, help="runs of --targets (median reported)")
    ap.add_argument("--markdown", type=Path, help="also write the table and targets as Markdown here")
    args = ap.parse_args(argv)
    native.BACKEND = args.backend
    warnings.filterwarnings("ignore")
    t0 = time.monotonic()
    budget = timing.Budget.quick() if args.quick else timing.Budget()
    meta = machine()
    if args.targets:
        return targets_main(args, meta, budget, t0)
    rows, served_down = run_subjects(plan(args.quick), budget)
    print("  floors: wmr-server bench ...", file=sys.stderr)
    fl = floors.run(quick=args.quick)
    add_floors(rows, fl)
    print("  server CPU ...", file=sys.stderr)
    if args.backend == "local":
        cpu = {"available": False, "reason": "--backend local: no server"}
    elif served_down is None:
        cpu = server_cpu.measure(seconds=1.0 if args.quick else 3.0)
    else:
        cpu = {"available": False, "reason": served_down}
    tr = run_training(args.quick, served_down)
    report.add_ratios(rows)
    ts = report.targets(rows, cpu)
    args.out.mkdir(parents=True, exist_ok=True)
    png, js = args.out / "perf.png", args.out / "perf.json"
    report.plot(rows, png)
    elapsed = time.monotonic() - t0
    report.write_json(
        {"machine": meta, "quick": args.quick, "backend": args.backend, "budget": vars(budget), "elapsed_s": elapsed, "rows": rows,
         "floors": fl, "server_cpu": cpu, "training": tr, "targets": ts},
        js,
    )
    print(f"\nwmr-gym performance, {meta['date']}, {meta['cpu']}, {meta['cores']} cores, "
          f"Python {meta['python']}{' (quick)' if args.quick else ''}, wmr-gym backend: {args.backend}")
    load0, load1 = meta["load_average_at_start"][0], os.getloadavg()[0]
    print(f"load average (1 min) at start {load0:.2f}, at end {load1:.2f}"
          + ("  -- the machine was busy: figures are low and noisy, rerun when idle" if load0 > 1.0 else ""))
    print("ratio = this row's env-steps/s / the 'vs' row's (reference rows vs wmr-gym: < 1 means wmr-gym is faster)\n")
    print(report.table(rows))
    print()
    print(training_text(tr))
    print()
    print(cpu_text(cpu))
    print("\ntargets:")
    print(report.targets_text(ts))
    if args.markdown:
        report.write_markdown(args.markdown, report.markdown(meta, rows, ts, [ts]))
        print(f"wrote {args.markdown}")
    print(f"\nwrote {png} and {js} in {elapsed:.0f} s")
    return 0


if __name__ == "__main__":
    sys.exit(main())
