"""Which figures a benchmark writes, and their file names (drawing is :mod:`wmr_gym.benchmark.plots`).

Per policy: ``paper-fig4-<policy>.png`` and ``paper-fig7-<policy>.png`` (the paths of Figs. 4
and 7), ``case-<case>-<policy>.png`` for each paper case (path, pose and velocities against
time, as Figs. 4-9), and ``paths-<suite>-<policy>.png`` with the traced episodes of the other
suites; per suite: ``summary-<suite>.png`` (error distributions per policy).
"""

from __future__ import annotations

from pathlib import Path
from typing import TYPE_CHECKING

from . import plots

if TYPE_CHECKING:
    from .run import Benchmark

_GROUPS = {"fig4": "Fig. 4: start (3, 2, 180°), four goal headings", "fig7": "Fig. 7: four starts, goal heading 90°"}


def write_figures(bench: "Benchmark", out: Path) -> list[Path]:
    """Draws every figure of `bench` into `out`; returns the files written."""
    files: list[Path] = []
    for s in bench.suites:
        for p in bench.policies:
            traced = [r for r in bench.results[(s.name, p.name)] if r.trace is not None and len(r.trace)]
            if s.name == "paper":
                for group, caption in _GROUPS.items():
                    sel = [r for r in traced if r.episode.name.startswith(group)]
                    if sel:
                        files.append(
                            plots.paths_figure(
                                out / f"paper-{group}-{p.name}.png",
                                [(r.episode.name, r.trace, r.reset_info) for r in sel],  # type: ignore[misc]
                                f"{caption} — {p.name}, reference {s.reference}",
                            )
                        )
                for r in traced:
                    m = r.metrics
                    title = (
                        f"{r.episode.name} {p.name} ({m['reference']} reference, {m['direction']}): "
                        f"centre {m['final_centre_error_m'] * 100:.2f} cm, point {m['final_point_error_m'] * 100:.2f} cm, "
                        f"orientation {m['final_orientation_error_deg']:.2f}°, MSE {m['tracking_mse_m2'] * 1e4:.3f} cm²"
                    )
                    files.append(plots.case_figure(out / f"case-{r.episode.name}-{p.name}.png", r.trace, r.reset_info, title))  # type: ignore[arg-type]
            elif traced:
                files.append(
                    plots.paths_figure(
                        out / f"paths-{s.name}-{p.name}.png",
                        [(r.episode.name, r.trace, r.reset_info) for r in traced],  # type: ignore[misc]
                        f"suite {s.name}: first {len(traced)} episodes — {p.name}, reference {s.reference}",
                    )
                )
        per_policy = [(p.name, bench.records_of(s.name, p.name)) for p in bench.policies]
        files.append(plots.summary_figure(out / f"summary-{s.name}.png", per_policy, f"suite {s.name}: {s.description}"))
    return files
