"""Turns measured figures into the printed table, the target checks, the PNG and the JSON.

Why separate: the numbers are taken once (``perf.py``); how they are compared lives here. Each
row's ratio is its env-steps/s over that of the row named in "vs": for a reference row, its
wmr-gym counterpart (below 1: wmr-gym is faster by 1/ratio); for a wmr-gym row, the reference it
replaces (above 1: wmr-gym is faster). Where the wmr-gym counterpart is missing, a reference row
is compared with the NumPy / pure-Python reference instead.
"""

from __future__ import annotations

import json
from pathlib import Path


def _counterparts(key: str, group: str, n: int) -> list[str]:
    """Rows to compare `key` with, first available wins."""
    table = {
        "pure": [f"wmr_raw_1"],
        "pure_make": ["wmr_make", "pure_raw"],
        "numpy": [f"wmr_vec_{n}", "pure_raw"],
        "numpy_noref": [f"wmr_vec_noref_{n}", f"numpy_{n}"],
        "wmr_vec_noref": [f"numpy_noref_{n}"],
        "async": [f"wmr_vec_{n}", f"numpy_{n}"],
        "subproc": [f"wmr_sb3_{n}", f"numpy_{n}"],
        "dummy": [f"wmr_sb3_{n}", f"numpy_{n}"],
        "envpool": [f"wmr_vec_{n}", f"numpy_{n}"],
        "wmr_raw": ["pure_raw" if n == 1 else f"numpy_{n}"],
        "wmr_make": ["pure_make"],
        "wmr_vec": [f"numpy_{n}"],
        "wmr_sb3": [f"numpy_{n}"],
        "wmr_local": ["pure_raw" if n == 1 else f"numpy_{n}"],
        "floor": ["wmr_raw_1"],
    }
    return table.get(group, [])


def add_ratios(rows: dict[str, dict]) -> None:
    """Sets each row's "vs" and "ratio" (steps/s over the vs row's steps/s) in place."""
    for key, row in rows.items():
        row["vs"], row["ratio"] = None, None
        if row.get("steps_per_s") is None:
            continue
        for other in _counterparts(key, row["group"], row["n"]):
            o = rows.get(other)
            if o and o.get("steps_per_s"):
                row["vs"], row["ratio"] = other, row["steps_per_s"] / o["steps_per_s"]
                break


def short(reason: str | None, width: int = 70) -> str:
    """First line of a reason, cut to `width` characters (the JSON keeps it whole)."""
    line = (reason or "?").strip().splitlines()[0] if (reason or "").strip() else "?"
    return line if len(line) <= width else line[: width - 3] + "..."


def _fmt(v, spec: str) -> str:
    return "-" if v is None else format(v, spec)


def _cells(r: dict) -> list[str] | None:
    """steps/s, p50, p99, ratio and vs of a measured row, formatted (None: not measured)."""
    if r.get("steps_per_s") is None:
        return None
    return [_fmt(r["steps_per_s"], ",.0f"), _fmt(r.get("p50_us"), ".1f"), _fmt(r.get("p99_us"), ".1f"),
            _fmt(r["ratio"], ".2f"), r["vs"] or ""]


def table(rows: dict[str, dict]) -> str:
    """The fixed-width table of every row."""
    head = f"{'row':<40} {'N':>5} {'steps/s':>13} {'p50 us':>10} {'p99 us':>10} {'ratio':>8}  vs"
    lines = [head, "-" * len(head)]
    for r in rows.values():
        c = _cells(r)
        if c is None:
            lines.append(f"{r['label']:<40} {r['n']:>5} {'not available: ' + short(r.get('reason'))}")
        else:
            lines.append(f"{r['label']:<40} {r['n']:>5} {c[0]:>13} {c[1]:>10} {c[2]:>10} {c[3]:>8}  {c[4]}")
    return "\n".join(lines)


def _rate(rows, key):
    r = rows.get(key) or {}
    return r.get("steps_per_s")


def targets(rows: dict[str, dict], cpu: dict | None) -> list[dict]:
    """The targets (``docs/performance.md``, the server CPU ones included), each with its measured value, goal and
    verdict (None: unmeasured); the server-CPU ones only with `cpu`."""

    def ratio(a, b, goal, name):
        x, y = _rate(rows, a), _rate(rows, b)
        v = None if not (x and y) else x / y
        return {"target": name, "value": v, "goal": f">= {goal}", "met": None if v is None else v >= goal}

    out = [
        ratio("wmr_make", "pure_make", 1.0, "one-env gym.make steps/s vs pure-Python gym.make"),
        ratio("wmr_vec_1024", "numpy_1024", 3.0, "N=1024 make_vec steps/s vs NumPy VectorEnv"),
        ratio("wmr_vec_4096", "numpy_4096", 3.0, "N=4096 make_vec steps/s vs NumPy VectorEnv"),
        ratio("wmr_vec_noref_1024", "numpy_noref_1024", 3.0, "N=1024 make_vec vs NumPy, no reference entries"),
        ratio("wmr_vec_noref_4096", "numpy_noref_4096", 3.0, "N=4096 make_vec vs NumPy, no reference entries"),
    ]
    vec = rows.get("wmr_vec_1024") or {}
    v = vec["p90_us"] / vec["p50_us"] if vec.get("p90_us") and vec.get("p50_us") else None
    out.append({"target": "N=1024 make_vec step p90 / p50", "value": v, "goal": "<= 2.0",
                "met": None if v is None else v <= 2.0})
    raw1, rt = rows.get("wmr_raw_1") or {}, rows.get("floor_round_trip") or {}
    v = raw1["p50_us"] / rt["p50_us"] if raw1.get("p50_us") and rt.get("p50_us") else None
    out.append({"target": "raw one-env step p50 / bare round-trip p50", "value": v, "goal": "<= 1.5",
                "met": None if v is None else v <= 1.5})
    if cpu is None:  # not measured in this run (``--targets``)
        return out
    for k, goal, name in (("idle_pct", 1.0, "server CPU % idle"), ("sleeping_client_pct", 5.0, "server CPU % with a sleeping client")):
        v = cpu.get(k) if cpu.get("available") else None
        out.append({"target": name, "value": v, "goal": f"<= {goal} (near 0)", "met": None if v is None else v <= goal})
    return out


def targets_text(ts: list[dict]) -> str:
    lines = []
    for t in ts:
        verdict = "not measured" if t["met"] is None else ("met" if t["met"] else "NOT met")
        lines.append(f"  {t['target']:<58} {_fmt(t['value'], '.2f'):>8}  goal {t['goal']:<16} {verdict}")
    return "\n".join(lines)


def median_targets(per_run: list[list[dict]]) -> list[dict]:
    """Each target's median value over runs (runs without a value are left out), and whether
    it is met in every run (``met``) and in how many (``runs_met``): a target holds for a
    user only if no run misses it."""
    import statistics

    out = []
    for i, t in enumerate(per_run[0]):
        vals = [run[i]["value"] for run in per_run if run[i]["value"] is not None]
        v = statistics.median(vals) if vals else None
        runs_met = sum(bool(run[i]["met"]) for run in per_run)
        met = None if v is None else runs_met == len(per_run)
        out.append({**t, "value": v, "met": met, "runs_met": runs_met, "runs": len(per_run)})
    return out


def _verdict(t: dict, not_met: str = "NOT met") -> str:
    """``met`` (in every run), ``NOT met (k of n runs)``, or ``not measured``."""
    if t["met"] is None:
        return "not measured"
    return "met" if t["met"] else f"{not_met} ({t['runs_met']} of {t['runs']} runs)"


def median_targets_text(per_run: list[list[dict]], med: list[dict]) -> str:
    """One line per target: the value of each run, then the median and the verdict."""
    lines = []
    for i, t in enumerate(med):
        runs = " ".join(_fmt(run[i]["value"], ".2f") for run in per_run)
        verdict = _verdict(t)
        lines.append(f"  {t['target']:<50} {runs:<18} median {_fmt(t['value'], '.2f'):>6}  goal {t['goal']:<8} {verdict}")
    return "\n".join(lines)


def markdown(meta: dict, rows: dict[str, dict], med: list[dict], per_run: list[list[dict]]) -> str:
    """The table of one run and the targets (median over `per_run`) as a Markdown section."""
    out = [
        f"Measured {meta['date']} on {meta['cpu']} ({meta['cores']} cores), Python {meta['python']}; "
        f"load average at start {meta['load_average_at_start'][0]:.2f}; targets: median of {len(per_run)} run(s); the table is the last run's.",
        "",
        "| target | per run | median | goal | verdict (every run) |",
        "| --- | --- | --- | --- | --- |",
    ]
    for i, t in enumerate(med):
        runs = ", ".join(_fmt(run[i]["value"], ".2f") for run in per_run)
        verdict = _verdict(t, not_met="**not met**")
        out.append(f"| {t['target']} | {runs} | {_fmt(t['value'], '.2f')} | {t['goal']} | {verdict} |")
    out += ["", "| row | N | env-steps/s | p50 us | p99 us | ratio | vs |", "| --- | --- | --- | --- | --- | --- | --- |"]
    for r in rows.values():
        c = _cells(r) or [f"not available: {short(r.get('reason'))}", "", "", "", ""]
        out.append(f"| {r['label']} | {r['n']} | " + " | ".join(c) + " |")
    return "\n".join(out) + "\n"


#: Lines between which ``write_markdown`` puts the generated section; the rest of the file is
#: left as written by hand.
BEGIN, END = "<!-- generated by perf/perf.py: begin -->", "<!-- generated by perf/perf.py: end -->"


def write_markdown(path: Path, section: str) -> None:
    """Puts `section` between the markers in `path` (made, with the markers, if absent)."""
    text = path.read_text() if path.exists() else ""
    if BEGIN in text and END in text:
        head, rest = text.split(BEGIN, 1)
        tail = rest.split(END, 1)[1]
    else:
        head, tail = (text + "\n" if text else ""), "\n"
    path.write_text(f"{head}{BEGIN}\n{section}{END}{tail}")


def plot(rows: dict[str, dict], path: Path) -> None:
    """PNG of env-steps/s vs N, log-log: lines for batched runners, markers for the others."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    groups: dict[str, list[tuple[int, float]]] = {}
    labels: dict[str, str] = {}
    for r in rows.values():
        if r.get("steps_per_s"):
            groups.setdefault(r["group"], []).append((r["n"], r["steps_per_s"]))
            labels[r["group"]] = r["label"]
    fig, ax = plt.subplots(figsize=(10.5, 5.5))
    colors = plt.cm.tab20.colors
    for i, (g, pts) in enumerate(groups.items()):
        pts.sort()
        xs, ys = zip(*pts)
        style = dict(linewidth=2.2, marker="o") if g.startswith("wmr") else dict(linewidth=1.2, linestyle="--", marker="s")
        ax.plot(xs, ys, label=labels[g], color=colors[(2 * i) % 20 + (i // 10) % 2], **style)
    ax.set_xscale("log", base=2)
    ax.set_yscale("log")
    ax.set_xlabel("N (envs per step call)")
    ax.set_ylabel("env-steps/s (median window)")
    ax.set_title("WMR pose regulation: env-steps/s vs N")
    ax.grid(True, which="both", alpha=0.3)
    ax.legend(fontsize=8, loc="center left", bbox_to_anchor=(1.01, 0.5))
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def write_json(data: dict, path: Path) -> None:
    path.write_text(json.dumps(data, indent=2, default=str) + "\n")
