"""Figures of a benchmark, laid out like the paper's Figs. 4-9, plus summary plots.

- :func:`paths_figure` (Figs. 4 and 7): executed paths of several episodes in the plane, the
  virtual point z solid, its reference z^d dashed, the robot centre dotted, start and goal poses
  as arrows.
- :func:`case_figure` (Figs. 4-9 for one episode): the path in the plane; z1, z2 and theta
  against time with their references (Figs. 5 and 8); v and w against time with the values
  -d1, -d2 that reject a constant disturbance (Figs. 6 and 9); the tracking error |z - z^d|.
- :func:`summary_figure`: per policy, the distributions of the final centre error, the final
  |orientation error|, the tracking MSE and the control effort (box plots over episodes).

Traces are the arrays of :class:`wmr_gym.benchmark.runner.EpisodeResult` (columns
``TRACE_COLUMNS``). Figures are drawn off-screen (Agg canvas, no pyplot state) and saved as PNG.
"""

from __future__ import annotations

import math
from pathlib import Path
from typing import Any, Sequence

import numpy as np
from numpy.typing import NDArray

from .. import _core

_COLS = {n: i for i, n in enumerate((*_core.STATE_COLUMNS, "v", "w"))}
_DPI = 110


def _figure(w: float, h: float) -> Any:
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    fig = Figure(figsize=(w, h), dpi=_DPI, layout="constrained")
    FigureCanvasAgg(fig)
    return fig


def _save(fig: Any, path: Path) -> Path:
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, format="png")
    return path


def _pose_arrow(ax: Any, x: float, y: float, th: float, color: str, size: float) -> None:
    ax.annotate(
        "",
        xy=(x + size * math.cos(th), y + size * math.sin(th)),
        xytext=(x, y),
        arrowprops={"arrowstyle": "-|>", "color": color, "lw": 1.5},
    )


def _draw_plane(ax: Any, traces: Sequence[tuple[str, NDArray[np.float64], dict[str, Any]]]) -> None:
    """Draws each (label, trace, reset_info) in the plane, coloured per episode."""
    colors = [f"C{i % 10}" for i in range(len(traces))]
    span = 1.0
    for (label, tr, info), c in zip(traces, colors):
        ax.plot(tr[:, _COLS["zd_x"]], tr[:, _COLS["zd_y"]], "--", color=c, lw=1.0, alpha=0.8)
        ax.plot(tr[:, _COLS["z_x"]], tr[:, _COLS["z_y"]], "-", color=c, lw=1.6, label=label)
        ax.plot(tr[:, _COLS["x"]], tr[:, _COLS["y"]], ":", color=c, lw=1.0)
        sx, sy, sth = info["start"]
        span = max(span, float(np.ptp(tr[:, _COLS["x"]])), float(np.ptp(tr[:, _COLS["y"]])))
        ax.plot([sx], [sy], "o", color=c, ms=4)
        _pose_arrow(ax, sx, sy, sth, c, 0.06 * span)
    for _, _, info in traces:
        gx, gy, gth = info["goal"]
        ax.plot([gx], [gy], marker="*", color="k", ms=10, ls="none")
        _pose_arrow(ax, gx, gy, gth, "k", 0.06 * span)
    ax.set_aspect("equal", adjustable="datalim")
    ax.set_xlabel("x [m]")
    ax.set_ylabel("y [m]")
    ax.grid(True, alpha=0.3)


def paths_figure(
    path: Path,
    traces: Sequence[tuple[str, NDArray[np.float64], dict[str, Any]]],
    title: str,
) -> Path:
    """Figs. 4/7: the paths of several episodes in the plane, saved to `path`."""
    fig = _figure(7.0, 6.0)
    ax = fig.add_subplot(1, 1, 1)
    _draw_plane(ax, traces)
    ax.plot([], [], "k-", lw=1.6, label="z (virtual point)")
    ax.plot([], [], "k--", lw=1.0, label="z^d (reference)")
    ax.plot([], [], "k:", lw=1.0, label="robot centre")
    ax.legend(fontsize=7, loc="best")
    ax.set_title(title, fontsize=10)
    return _save(fig, path)


def case_figure(path: Path, trace: NDArray[np.float64], info: dict[str, Any], title: str) -> Path:
    """Figs. 4-9 for one episode: plane, pose vs time, velocities vs time, tracking error."""
    fig = _figure(14.0, 7.5)
    gs = fig.add_gridspec(3, 3, width_ratios=[1.3, 1.0, 1.0])
    t = trace[:, _COLS["t"]]
    ax = fig.add_subplot(gs[:, 0])
    _draw_plane(ax, [(title.split(" ")[0], trace, info)])
    ax.set_title("path in the plane (z solid, z^d dashed, centre dotted)", fontsize=9)

    gth = info["goal"][2]
    th = np.unwrap(trace[:, _COLS["theta"]])
    gth_near = gth + 2 * math.pi * round((th[-1] - gth) / (2 * math.pi))
    pose_panels = (
        ("z1 [m]", trace[:, _COLS["z_x"]], trace[:, _COLS["zd_x"]], "z1^d"),
        ("z2 [m]", trace[:, _COLS["z_y"]], trace[:, _COLS["zd_y"]], "z2^d"),
        ("theta [deg]", np.degrees(th), np.full_like(t, math.degrees(gth_near)), "theta^f"),
    )
    for row, (label, y, ref, ref_label) in enumerate(pose_panels):
        a = fig.add_subplot(gs[row, 1])
        a.plot(t, ref, "--", color="C3", lw=1.2, label=ref_label)
        a.plot(t, y, "-", color="C0", lw=1.2, label=label.split(" ")[0])
        a.set_ylabel(label)
        a.grid(True, alpha=0.3)
        a.legend(fontsize=7, loc="best")
        if row == 0:
            a.set_title("pose vs time (Figs. 5, 8)", fontsize=9)
        if row == 2:
            a.set_xlabel("t [s]")

    d = info["disturbance_at_start"]
    const = bool(info.get("disturbance_constant", True))
    for row, (label, col, dv) in enumerate((("v [m/s]", "v", d[0]), ("w [rad/s]", "w", d[1]))):
        a = fig.add_subplot(gs[row, 2])
        a.plot(t, trace[:, _COLS[col]], "-", color="C0", lw=1.0, label=col)
        if const:
            a.axhline(-dv, color="C3", ls="--", lw=1.0, label=f"-d{row + 1} = {-dv:g}")
        a.set_ylabel(label)
        a.grid(True, alpha=0.3)
        a.legend(fontsize=7, loc="best")
        if row == 0:
            a.set_title("velocities vs time (Figs. 6, 9)", fontsize=9)
    a = fig.add_subplot(gs[2, 2])
    err = np.hypot(trace[:, _COLS["z_x"]] - trace[:, _COLS["zd_x"]], trace[:, _COLS["z_y"]] - trace[:, _COLS["zd_y"]])
    a.semilogy(t, np.maximum(err, 1e-6) * 100, color="C2", lw=1.0)
    a.set_ylabel("|z - z^d| [cm]")
    a.set_xlabel("t [s]")
    a.grid(True, alpha=0.3, which="both")
    fig.suptitle(title, fontsize=11)
    return _save(fig, path)


def summary_figure(path: Path, per_policy: Sequence[tuple[str, list[dict[str, Any]]]], title: str) -> Path:
    """Distributions per policy over the episodes of one suite (box plots, log scale)."""
    panels = (
        ("final centre error [cm]", lambda r: r["final_centre_error_m"] * 100),
        ("final |orientation error| [deg]", lambda r: abs(r["final_orientation_error_deg"])),
        ("tracking MSE [cm²]", lambda r: r["tracking_mse_m2"] * 1e4),
        ("control effort [∫ v²+w² dt]", lambda r: r["control_effort"]),
    )
    fig = _figure(3.4 * len(panels), 4.2)
    names = [n for n, _ in per_policy]
    for j, (label, f) in enumerate(panels):
        ax = fig.add_subplot(1, len(panels), j + 1)
        data = [np.maximum(np.array([f(r) for r in recs], dtype=float), 1e-6) for _, recs in per_policy]
        ax.boxplot(data, tick_labels=names, showfliers=True, whis=(5, 95))
        for i, x in enumerate(data):
            jitter = np.linspace(-0.15, 0.15, len(x)) if len(x) > 1 else np.zeros(1)
            ax.plot(np.full(len(x), i + 1.0) + jitter, x, ".", ms=3, alpha=0.4, color="C0")
        ax.set_yscale("log")
        ax.set_title(label, fontsize=9)
        ax.grid(True, axis="y", alpha=0.3, which="both")
        ax.tick_params(axis="x", labelrotation=30, labelsize=8)
    fig.suptitle(f"{title}  (log scale, values below 1e-6 drawn at 1e-6; whiskers 5-95 %)", fontsize=10)
    return _save(fig, path)


__all__ = ["paths_figure", "case_figure", "summary_figure"]
