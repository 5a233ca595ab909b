"""Terminal tables: a summary per suite and policy, and one row per episode for small suites.

Every row says the control period its policy ran at. Returns compare only between runs of one
control period and one reward config (the success bonus is paid per step, so the same
behaviour scores more at a shorter period): when the rows of a suite fall into more than one
such group, each return carries the letter of its group, and the legend under the table says
so.
"""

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
    ("estimate_mm", "est. rms mm"),
    ("estimate_deg", "est. rms deg"),
    ("return", "return"),
)


def _ms(period_s: float) -> str:
    return f"{period_s * 1e3:g} ms"


def suite_header(suite: Suite, tolerance_cm: float, tolerance_deg: float, periods: dict[str, float]) -> str:
    """One line naming the suite, its run definition, each policy's control period
    (`periods`, by policy name) and the success criterion."""
    distinct = sorted(set(periods.values()))
    if len(distinct) == 1:
        period = f"control period {_ms(distinct[0])} (every policy)"
    else:
        period = "control period " + ", ".join(f"{n} {_ms(cp)}" for n, cp in periods.items())
    return (
        f"== suite {suite.name}: {suite.description}; {len(suite.episodes)} episodes, "
        f"reference {suite.reference}, {period}, "
        f"tau {suite.tau:g} s; success = final error of the centre (ok centre) or of the virtual "
        f"point (ok point) < {tolerance_cm:g} cm and |orientation error| < {tolerance_deg:g} deg"
    )


def return_groups(keys: dict[str, Any]) -> dict[str, str]:
    """The letter of each policy's return group (A, B ... in order of first appearance) from
    its (control period, reward config) key; all "" when there is one group."""
    order: list[Any] = []
    for k in keys.values():
        if k not in order:
            order.append(k)
    if len(order) <= 1:
        return {name: "" for name in keys}
    return {name: chr(ord("A") + order.index(k)) for name, k in keys.items()}


def legend(groups: dict[str, str]) -> str:
    """The line under a suite's tables that says which returns compare."""
    if not any(groups.values()):
        return "return: sum of the served rewards; every row here has one control period and reward config, so all compare"
    return (
        "return: sum of the served rewards; returns compare only within one letter (same control "
        "period and reward config: the success bonus is paid per step)"
    )


def summary_table(summaries: list[tuple[str, dict[str, Any]]], periods: dict[str, float], groups: dict[str, str]) -> str:
    """Rows of mean, median and p95 per policy; `summaries` are (policy, :func:`summarise`),
    `periods` each policy's control period, `groups` the letter of its return group."""
    head = f"{'policy':<14} {'period':>7} {'ok centre':>9} {'ok point':>8} {'left':>4} {'stat':<6}" + "".join(
        f" {label:>12}" for _, label in _SUMMARY_COLS
    )
    lines = [head, "-" * len(head)]
    for name, s in summaries:
        for j, stat in enumerate(("mean", "median", "p95")):
            lead = (
                f"{name:<14} {_ms(periods[name]):>7} {100 * s['success_rate']:>8.1f}% "
                f"{100 * s['success_point_rate']:>7.1f}% {s['left_arena']:>4}"
                if j == 0
                else f"{'':<14} {'':>7} {'':>9} {'':>8} {'':>4}"
            )
            cells = "".join(
                f" {s[key][stat]:>12.4g}" if key != "return" else f" {_grouped(s[key][stat], groups[name], 12)}"
                for key, _ in _SUMMARY_COLS
            )
            lines.append(lead + f" {stat:<6}" + cells)
    return "\n".join(lines)


def _grouped(value: float, group: str, width: int) -> str:
    """A return in a column of `width`, followed by its group letter when there is one."""
    return f"{value:>{width}.4g}" if not group else f"{f'{value:.4g} {group}':>{width}}"


def _scaled(v: float | None, scale: float, width: int) -> str:
    """`v * scale` in a column of `width`, or "-" for an absent figure (never planned)."""
    return f"{'-':>{width}}" if v is None else f"{v * scale:>{width}.3f}"


def episode_table(records: list[dict[str, Any]], groups: dict[str, str]) -> str:
    """One row per episode, laid out like ``wmr-server baseline``'s table (then the return, the
    successes and the control period); `groups` gives the letter of each policy's return group."""
    head = (
        f"{'episode':<16} {'policy':<10} {'ref':<7} {'direction':<9} {'traj':<8} {'point cm':>9} "
        f"{'centre cm':>9} {'orient°':>9} {'MSE cm²':>8} {'peak v':>6} {'peak w':>6} {'effort':>8} {'return':>9} {'ok centre':>9} {'ok point':>8} {'period':>7}"
    )
    lines = [head]
    for r in records:
        lines.append(
            f"{r['name']:<16} {r['policy']:<10} {r['reference']:<7} {r['direction']:<9} {r['trajectory']:<8} "
            f"{_scaled(r['final_point_error_m'], 100, 9)} {r['final_centre_error_m'] * 100:>9.3f} "
            f"{r['final_orientation_error_deg']:>9.3f} {_scaled(r['tracking_mse_m2'], 1e4, 8)} "
            f"{r['peak_v']:>6.3f} {r['peak_w']:>6.3f} {r['control_effort']:>8.3f} {_grouped(r['return'], groups[r['policy']], 9)} "
            f"{'yes' if r['success'] else 'no':>9} {'yes' if r['success_point'] else 'no':>8} "
            f"{_ms(r['control_period_s']):>7}"
        )
    return "\n".join(lines)
