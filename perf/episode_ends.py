"""What an episode end costs a vector step: `gym.make_vec` steps at N envs in which every env
ends, against steps in which none does, timed in the same run.

All envs are reset together and their episodes have one length, so every `--episode-steps`-th
step ends all of them at once (with ``NEXT_STEP``, the step after it resets them all: that step
is the one timed as the end). Prints, per run, the median of the all-end steps and of the
other steps, their ratio (target <= 1.5), the mean ratio, and the other steps' p90 / median
(target <= 2):

    .venv/bin/python perf/episode_ends.py [--num-envs 1024] [--runs 5] [--ends 60] [--backend local]

``--backend local`` steps the same envs in this process, without the server: what is left
of the ratio there is the engine's work (resets, metrics), not the transport.
"""

from __future__ import annotations

import argparse
import platform
import time

import gymnasium as gym
import numpy as np

import wmr_gym  # noqa: F401  (registers the ids)


def cpu() -> str:
    """The CPU model, for the figures' record."""
    try:
        with open("/proc/cpuinfo") as f:
            for line in f:
                if line.startswith("model name"):
                    return line.split(":", 1)[1].strip()
    except OSError:
        pass
    return platform.processor() or "unknown"


def run(n: int, episode_steps: int, ends: int, mode: str, backend: str) -> dict[str, float]:
    """Times `ends` episodes' worth of steps of `n` envs; returns the figures of one run."""
    venv = gym.make_vec(
        "WMR/PoseRegulation-v0", num_envs=n, tau=episode_steps * 0.05, control_period=0.05,
        autoreset_mode=mode, backend=backend,
    )
    try:
        venv.reset(seed=0)
        actions = np.zeros((n, 2), np.float32)
        for _ in range(2 * episode_steps):  # warm-up: the server, caches, first seeds
            venv.step(actions)
        end, other = [], []
        resets = False  # NEXT_STEP: this step resets the envs the last one ended
        for _ in range(ends * episode_steps):
            t0 = time.perf_counter()
            _, _, term, trunc, _ = venv.step(actions)
            dt = time.perf_counter() - t0
            ended = bool((term | trunc).all())
            (end if (resets if mode == "NextStep" else ended) else other).append(dt)
            resets = ended
    finally:
        venv.close()
    end_a, other_a = np.array(end), np.array(other)
    med_o = float(np.median(other_a))
    return {
        "end_ms": 1e3 * float(np.median(end_a)),
        "other_ms": 1e3 * med_o,
        "ratio": float(np.median(end_a)) / med_o,
        "mean_ratio": float(end_a.mean() / other_a.mean()),
        "p90_over_median": float(np.percentile(other_a, 90)) / med_o,
    }


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--num-envs", type=int, default=1024)
    ap.add_argument("--episode-steps", type=int, default=20)
    ap.add_argument("--ends", type=int, default=60, help="all-end steps per run")
    ap.add_argument("--runs", type=int, default=5)
    ap.add_argument("--mode", default="SameStep", choices=["SameStep", "NextStep"])
    ap.add_argument("--backend", default="server", choices=["server", "local"])
    a = ap.parse_args()
    print(f"CPU: {cpu()}; N = {a.num_envs}, {a.episode_steps}-step episodes, {a.mode}, {a.backend} backend")
    print(f"{'run':>3} {'all end ms':>10} {'none ms':>8} {'ratio':>6} {'mean ratio':>10} {'p90/median':>10}")
    worst = 0.0
    for r in range(a.runs):
        f = run(a.num_envs, a.episode_steps, a.ends, a.mode, a.backend)
        worst = max(worst, f["ratio"])
        print(f"{r:>3} {f['end_ms']:>10.3f} {f['other_ms']:>8.3f} {f['ratio']:>6.2f} {f['mean_ratio']:>10.2f} {f['p90_over_median']:>10.2f}")
    print(f"worst ratio {worst:.2f} (target <= 1.5)")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
