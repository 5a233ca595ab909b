"""Terminal tables: a summary per suite and policy, and one row per episode for small suites."""

from __future__ import annotations

from typing import Any

from .suites import Suite

_SUMMARY_COLS = (
    ("centre_cm", "centre cm"),
    ("point_cm", "point cm"),
    ("orient_deg", "|orient| deg"),
    ("mse_cm2", "MSE cm2"),
    ("effort", "effort"),
    ("peak_v", "peak v m/s"),
    ("peak_w", "peak w rad/s"),
    ("return", "return"),
    ("estimate_mm", "est. rms mm"),
    ("estimate_deg", "est. rms deg"),
)


def suite_header(suite: Suite, tolerance_cm: float, tolerance_deg: float) -> str:
    """One line naming the suite, its run definition and the success criterion."""
    return (
        f"== suite {suite.name}: {suite.description}; {len(suite.episodes)} episodes, "
        f"reference {suite.reference}, control period {suite.control_period * 1e3:g} ms, "
        f"tau {suite.tau:g} s; success = final error of the centre (ok centre) or of the virtual "
        f"point (ok point) < {tolerance_cm:g} cm and |orientation error| < {tolerance_deg:g} deg"
    )


def summary_table(summaries: list[tuple[str, dict[str, Any]]]) -> str:
    """Rows of mean, median and p95 per policy; `summaries` are (policy, :func:`summarise`)."""
    head = f"{'policy':<14} {'ok centre':>9} {'ok point':>8} {'left':>4} {'stat':<6}" + "".join(
        f" {label:>12}" for _, label in _SUMMARY_COLS
    )
    lines = [head, "-" * len(head)]
    for name, s in summaries:
        for j, stat in enumerate(("mean", "median", "p95")):
            lead = (
                f"{name:<14} {100 * s['success_rate']:>8.1f}% {100 * s['success_point_rate']:>7.1f}% "
                f"{s['left_arena']:>4}"
                if j == 0
                else f"{'':<14} {'':>9} {'':>8} {'':>4}"
            )
            lines.append(lead + f" {stat:<6}" + "".join(f" {s[key][stat]:>12.4g}" for key, _ in _SUMMARY_COLS))
    return "\n".join(lines)


def _scaled(v: float | None, scale: float, width: int) -> str:
    """`v * scale` in a column of `width`, or "-" for an absent figure (never planned)."""
    return f"{'-':>{width}}" if v is None else f"{v * scale:>{width}.3f}"


def episode_table(records: list[dict[str, Any]]) -> str:
    """One row per episode, laid out like ``wmr-server baseline``'s table."""
    head = (
        f"{'episode':<16} {'policy':<10} {'ref':<7} {'direction':<9} {'traj':<8} {'point cm':>9} "
        f"{'centre cm':>9} {'orient°':>9} {'MSE cm²':>8} {'peak v':>6} {'peak w':>6} {'effort':>8} {'return':>9} {'ok centre':>9} {'ok point':>8}"
    )
    lines = [head]
    for r in records:
        lines.append(
            f"{r['name']:<16} {r['policy']:<10} {r['reference']:<7} {r['direction']:<9} {r['trajectory']:<8} "
            f"{_scaled(r['final_point_error_m'], 100, 9)} {r['final_centre_error_m'] * 100:>9.3f} "
            f"{r['final_orientation_error_deg']:>9.3f} {_scaled(r['tracking_mse_m2'], 1e4, 8)} "
            f"{r['peak_v']:>6.3f} {r['peak_w']:>6.3f} {r['control_effort']:>8.3f} {r['return']:>9.4g} "
            f"{'yes' if r['success'] else 'no':>9} {'yes' if r['success_point'] else 'no':>8}"
        )
    return "\n".join(lines)
