"""Flat per-episode records, the summary statistics over them, and their CSV/JSON files.

A record is one row per (suite, policy, episode) with plain values only, so the CSV and the
JSON hold the same rows: floats are written with ``repr`` (shortest round-trip form, the form
``json`` uses too), booleans as ``true``/``false``, and the reset options as compact JSON text
(``env.reset(seed=row["seed"], options=json.loads(row["options"]))`` replays the episode).
Nothing time-dependent goes into either file, so the same command writes identical files.
"""

from __future__ import annotations

import csv
import json
import math
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Iterable

import numpy as np
from numpy.typing import NDArray

from .. import _core
from .suites import Episode

#: Columns of a trace: the true state (``_core.STATE_COLUMNS``) then the applied command.
TRACE_COLUMNS: tuple[str, ...] = (*_core.STATE_COLUMNS, "v", "w")


@dataclass
class EpisodeResult:
    """What one episode produced: its definition, reset info, metrics and optional trace."""

    episode: Episode
    reset_info: dict[str, Any]
    metrics: dict[str, Any]
    #: (steps, len(TRACE_COLUMNS)) float64: the state at t_k and the command held over
    #: [t_k, t_k + dt], k = 0 .. steps - 1 (world frame, m, rad, m/s, rad/s); None if untraced.
    trace: NDArray[np.float64] | None = None
    #: Sum of the rewards the env served over the episode.
    episode_return: float = 0.0


#: Metrics copied from the env's ``info["metrics"]`` into each record, in column order: every
#: metric the server reports.
METRICS: tuple[str, ...] = tuple(_core.METRIC_NAMES)

COLUMNS = (
    "suite",
    "policy",
    "episode",
    "name",
    "seed",
    "reference",
    "direction",
    "trajectory",
    "tau_s",
    "control_period_s",
    "steps",
    "start_x_m",
    "start_y_m",
    "start_theta_deg",
    "goal_x_m",
    "goal_y_m",
    "goal_theta_deg",
    "d1_at_start",
    "d2_at_start",
    "left_arena",
    "success",
    "success_point",
    *METRICS,
    "return",
    "options",
)


def make_record(
    suite: str, policy: str, r: EpisodeResult, tolerance_cm: float, tolerance_deg: float
) -> dict[str, Any]:
    """The flat record of one episode; success is centre error < tol_cm and |orientation| < tol_deg
    (the same tolerances for every policy, whatever the env's own ``is_success`` tolerance), and
    ``return`` the sum of the rewards the env served (the reward of the policy's session config)."""
    info, m = r.reset_info, r.metrics
    start, goal = info["start"], info["goal"]
    d = info["disturbance_at_start"]
    rec: dict[str, Any] = {
        "suite": suite,
        "policy": policy,
        "episode": r.episode.index,
        "name": r.episode.name,
        "seed": r.episode.seed,
        "reference": m["reference"],
        "direction": m["direction"],
        "trajectory": m["trajectory"],
        "tau_s": float(info["tau"]),
        "control_period_s": float(info["control_period"]),
        "steps": int(m["steps"]),
        "start_x_m": float(start[0]),
        "start_y_m": float(start[1]),
        "start_theta_deg": math.degrees(start[2]),
        "goal_x_m": float(goal[0]),
        "goal_y_m": float(goal[1]),
        "goal_theta_deg": math.degrees(goal[2]),
        "d1_at_start": float(d[0]),
        "d2_at_start": float(d[1]),
        "left_arena": bool(m["left_arena"]),
        "success": is_success(m, tolerance_cm, tolerance_deg),
        "success_point": is_success(m, tolerance_cm, tolerance_deg, point="final_point_error_m"),
    }
    for k in METRICS:
        rec[k] = None if m[k] is None else float(m[k])  # None: an episode that never planned
    rec["return"] = float(r.episode_return)
    rec["options"] = json.dumps(r.episode.options, sort_keys=True, separators=(",", ":"))
    return rec


def is_success(
    m: dict[str, Any], tolerance_cm: float, tolerance_deg: float, point: str = "final_centre_error_m"
) -> bool:
    """The robot's centre within `tolerance_cm` of the goal and its heading within `tolerance_deg`
    at t = tau, without leaving the arena. The centre is what ``success`` judges, so controllers
    and learned policies are held to the same physical outcome; ``success_point`` judges the
    virtual point instead (``point="final_point_error_m"``), which is what the paper reference
    regulates (its centre error is l = 10 cm by construction) and what ``wmr-server baseline``'s
    summary counts in paper mode. An absent figure (an episode that never planned) is no
    success."""
    return bool(
        not m["left_arena"]
        and m[point] is not None
        and m[point] * 100.0 < tolerance_cm
        and abs(m["final_orientation_error_deg"]) < tolerance_deg
    )


def _cell(v: Any) -> str:
    if v is None:
        return ""  # absent (read back as None)
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, float):
        return repr(v)
    return str(v)


def write_csv(path: Path, records: Iterable[dict[str, Any]]) -> None:
    """Writes the records as CSV with :data:`COLUMNS` (see the module doc for value forms)."""
    with path.open("w", newline="", encoding="utf-8") as f:
        w = csv.writer(f, lineterminator="\n")
        w.writerow(COLUMNS)
        for r in records:
            w.writerow([_cell(r[c]) for c in COLUMNS])


def write_json(path: Path, meta: dict[str, Any], records: list[dict[str, Any]], summary: list[dict[str, Any]]) -> None:
    """Writes ``{"meta", "summary", "episodes"}``; the episodes are the CSV's rows."""
    doc = {"meta": meta, "summary": summary, "episodes": [{c: r[c] for c in COLUMNS} for r in records]}
    path.write_text(json.dumps(doc, indent=1, allow_nan=True) + "\n", encoding="utf-8")


def read_csv(path: Path) -> list[dict[str, Any]]:
    """Reads a CSV written by :func:`write_csv` back into typed records (for checks and tools)."""
    ints = {"episode", "seed", "steps"}
    bools = {"left_arena", "success", "success_point"}
    strs = {"suite", "policy", "name", "reference", "direction", "trajectory", "options"}
    out = []
    with path.open(newline="", encoding="utf-8") as f:
        for row in csv.DictReader(f):
            rec: dict[str, Any] = {}
            for k, v in row.items():
                if v == "" and k not in strs:
                    rec[k] = None
                elif k in ints:
                    rec[k] = int(v)
                elif k in bools:
                    rec[k] = v == "true"
                elif k in strs:
                    rec[k] = v
                else:
                    rec[k] = float(v)
            out.append(rec)
    return out


#: Summary quantities: (key, record field, scale, absolute value first).
SUMMARY_FIELDS = (
    ("centre_cm", "final_centre_error_m", 100.0, False),
    ("point_cm", "final_point_error_m", 100.0, False),
    ("orient_deg", "final_orientation_error_deg", 1.0, True),
    ("mse_cm2", "tracking_mse_m2", 1e4, False),
    ("effort", "control_effort", 1.0, False),
    ("peak_v", "peak_v", 1.0, False),
    ("peak_w", "peak_w", 1.0, False),
    ("return", "return", 1.0, False),
    ("estimate_mm", "estimate_position_rms_m", 1000.0, False),
    ("estimate_deg", "estimate_heading_rms_deg", 1.0, False),
)


def summarise(records: list[dict[str, Any]]) -> dict[str, Any]:
    """Success rate and mean/median/p95 of each :data:`SUMMARY_FIELDS` quantity over `records`."""
    n = len(records)
    out: dict[str, Any] = {
        "episodes": n,
        "success_rate": sum(r["success"] for r in records) / n if n else math.nan,
        "success_point_rate": sum(r["success_point"] for r in records) / n if n else math.nan,
        "left_arena": sum(r["left_arena"] for r in records),
    }
    for key, field, scale, absolute in SUMMARY_FIELDS:
        # absent figures (episodes that never planned) are left out, not counted as numbers
        x = np.array([r[field] for r in records if r[field] is not None], dtype=np.float64) * scale
        if not x.size:
            out[key] = {"mean": math.nan, "median": math.nan, "p95": math.nan}
            continue
        if absolute:
            x = np.abs(x)
        out[key] = {
            "mean": float(np.mean(x)),
            "median": float(np.median(x)),
            "p95": float(np.percentile(x, 95)),
        }
    return out
