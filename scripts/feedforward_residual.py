"""A scripted residual policy on STC: feed the odometry's disturbance estimate forward.

Why: it shows what the residual mode can reach with a policy that is linear in the
observation. The measured velocity over the last step minus the command applied is the
disturbance acting now (entries ``v_measured - v_applied`` and ``w_measured - w_applied``), so
the correction ``a = -(measured - applied) / residual_scale`` cancels most of it before STC
sees it. Prints success at 1 cm / 1 deg and 5 cm / 5 deg, median final errors and effort for
STC alone and STC plus this correction on the same episodes::

    .venv/bin/python scripts/feedforward_residual.py [--suite sinusoids] [--episodes 200] [--seed 2026]
"""

from __future__ import annotations

import argparse

import numpy as np

from wmr_gym import spaces
from wmr_gym.benchmark.suites import build_suite
from wmr_gym.vector import PoseRegulationVectorEnv


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--suite", default="sinusoids")
    p.add_argument("--episodes", type=int, default=200)
    p.add_argument("--seed", type=int, default=2026)
    p.add_argument("--scale", type=float, default=0.3, help="residual_scale")
    args = p.parse_args()
    suite = build_suite(args.suite, episodes=args.episodes, seed=args.seed, control_period=0.05)
    n = len(suite.episodes)
    for mode in ("stc", "stc + feedforward"):
        env = PoseRegulationVectorEnv(n, backend="local", tau=suite.tau, control_period=0.05,
                                      residual="stc", residual_scale=args.scale)
        idx = {k: spaces.index(env.task_spec, k) for k in ("v_applied", "w_applied", "v_measured", "w_measured")}
        obs, _ = env._session.reset(np.arange(n, dtype=np.uint32),
                                    np.array([e.seed for e in suite.episodes], np.uint64),
                                    [e.options for e in suite.episodes])
        for _ in range(env.task_spec["episode_steps"]):
            a = np.zeros((n, 2), np.float32)
            if mode != "stc":
                a[:, 0] = -(obs[:, idx["v_measured"]] - obs[:, idx["v_applied"]]) / args.scale
                a[:, 1] = -(obs[:, idx["w_measured"]] - obs[:, idx["w_applied"]]) / args.scale
            obs = env._session.step(np.clip(a, -1, 1), np.zeros(n, np.uint8))[0]
        m = env._session.metrics_many(np.arange(n, dtype=np.uint32))
        c = np.array([x["final_centre_error_m"] for x in m]) * 100
        o = np.abs([x["final_orientation_error_deg"] for x in m])
        e = np.array([x["control_effort"] for x in m])
        print(f"{args.suite:10s} {mode:18s} ok 1 cm/1 deg {100 * np.mean((c < 1) & (o < 1)):5.1f} %  "
              f"ok 5 cm/5 deg {100 * np.mean((c < 5) & (o < 5)):5.1f} %  centre median {np.median(c):.3f} cm  "
              f"orient median {np.median(o):.3f} deg  effort {e.mean():.3f}")
        env.close()


if __name__ == "__main__":
    main()
