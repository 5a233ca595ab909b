"""Timing windows: warm up, then repeat fixed-length windows and report medians.

Why: figures on a shared 2-core VM are noisy. Each measurement calls one step function in a
tight loop; the throughput of a window is its env-steps over its wall time, and the figure
reported is the median over windows. Per-call latencies from all windows give p50/p90/p99.
"""

from __future__ import annotations

import statistics
import time
from dataclasses import asdict, dataclass
from typing import Callable


@dataclass
class Budget:
    """How long to measure one subject: warm-up seconds, window seconds and window count."""

    warmup_s: float = 0.3
    window_s: float = 0.25
    windows: int = 7

    @classmethod
    def quick(cls) -> "Budget":
        return cls(warmup_s=0.1, window_s=0.08, windows=3)


@dataclass
class Result:
    """One measured subject: env-steps/s (median window), per-call latency p50/p90/p99 in us."""

    steps_per_s: float
    p50_us: float
    p99_us: float
    p90_us: float
    calls: int
    envs_per_call: int

    def as_dict(self) -> dict:
        return asdict(self)


def _percentile(sorted_ns: list[int], q: float) -> float:
    i = min(len(sorted_ns) - 1, max(0, round(q * (len(sorted_ns) - 1))))
    return sorted_ns[i] / 1e3


def measure(step: Callable[[], object], envs_per_call: int, budget: Budget) -> Result:
    """Times `step` (one call steps `envs_per_call` envs) over the budget's windows."""
    clock = time.perf_counter_ns
    end = clock() + int(budget.warmup_s * 1e9)
    warm = 0
    t0 = clock()
    while True:
        step()
        warm += 1
        now = clock()
        if now >= end and warm >= 3:
            break
    per_call_s = (now - t0) / 1e9 / warm
    calls = max(2, int(budget.window_s / max(per_call_s, 1e-9)))
    rates: list[float] = []
    lat: list[int] = []
    for _ in range(budget.windows):
        start = clock()
        prev = start
        for _ in range(calls):
            step()
            now = clock()
            lat.append(now - prev)
            prev = now
        rates.append(calls * envs_per_call / ((prev - start) / 1e9))
    lat.sort()
    return Result(
        steps_per_s=statistics.median(rates),
        p50_us=_percentile(lat, 0.50),
        p99_us=_percentile(lat, 0.99),
        p90_us=_percentile(lat, 0.90),
        calls=calls * budget.windows,
        envs_per_call=envs_per_call,
    )
