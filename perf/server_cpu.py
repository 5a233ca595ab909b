"""Server CPU use when idle and when its client sleeps between steps.

Why: a server that spins to cut latency must not burn a core while the learner is busy elsewhere
(an SB3 gradient update, a slow policy). The figure is the server process's utime + stime over a
wall-clock window, as a percentage of one core: idle (a session open, no requests), with a client
that sleeps `sleep_s` after every step, and, for scale, with a client that steps flat out.
"""

from __future__ import annotations

import time

import native


def _share(pid: int, seconds: float, work) -> tuple[float, int]:
    """Percent of one core the process used while `work()` ran repeatedly for `seconds`, and
    how many times it ran."""
    c0, t0 = native.cpu_seconds(pid), time.monotonic()
    calls = 0
    while time.monotonic() - t0 < seconds:
        work()
        calls += 1
    return 100.0 * (native.cpu_seconds(pid) - c0) / (time.monotonic() - t0), calls


def measure(seconds: float = 3.0, sleep_s: float = 0.01) -> dict:
    """Server CPU %, or {"available": False, "reason": ...}."""
    why = native.availability()
    if why is not None:
        return {"available": False, "reason": why}
    try:
        step, close = native.step_fn_for_cpu()
    except Exception as e:  # noqa: BLE001
        return {"available": False, "reason": f"{type(e).__name__}: {e}"}
    try:
        for _ in range(100):
            step()
        pid = native.server_pid()
        if pid is None:
            return {"available": False, "reason": "no separate server process found"}
        idle, _ = _share(pid, seconds, lambda: time.sleep(0.05))
        sleepy, n_sleepy = _share(pid, seconds, lambda: (step(), time.sleep(sleep_s)))
        busy, n_busy = _share(pid, seconds, step)
        return {
            "available": True,
            "pid": pid,
            "window_s": seconds,
            "client_sleep_s": sleep_s,
            "idle_pct": idle,
            "sleeping_client_pct": sleepy,
            "sleeping_client_steps": n_sleepy,
            "busy_client_pct": busy,
            "busy_client_steps": n_busy,
        }
    finally:
        close()
