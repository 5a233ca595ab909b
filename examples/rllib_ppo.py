"""Train PPO with Ray RLlib on WMR/PoseRegulation-v0, then benchmark it beside PI and STC.

    .venv-rllib/bin/python examples/rllib_ppo.py                    # 20 minutes, local Ray
    .venv-rllib/bin/python examples/rllib_ppo.py --quick            # 2 small iterations, 8 episodes
    .venv-rllib/bin/python examples/rllib_ppo.py --address auto     # on a running cluster (docs/scale.md)

The env runners step the native batched vector env (``VECTOR_ENTRY_POINT``: one server round
trip per batch; ``--sync`` for RLlib's default vectorization instead), on the server of their
node (started by the first env runner there). The trained RLModule is saved with the task
config it trained in to ``OUT/policy`` (:func:`wmr_gym.rllib.save_policy`), then run by the
package's benchmark on seeded random episodes beside the paper's PI and STC, in its own
config and control period, the baselines in the suite's: the table is printed and
``OUT/benchmark`` gets ``episodes.csv``, ``table.txt`` and the plots. The same can be done
later with ``wmr-benchmark --suite random --policy rllib:OUT/policy --policy pi --policy stc``.
Needs the ``rllib`` extra (``scripts/venv-rllib.sh``).
"""

from __future__ import annotations

import argparse
import time
from pathlib import Path

import gymnasium as gym
import ray
from ray.rllib.algorithms.ppo import PPOConfig
from ray.rllib.core.rl_module.default_model_config import DefaultModelConfig

import wmr_gym
import wmr_gym.rllib
from wmr_gym.benchmark import build_suite, resolve_all, run_benchmark, write_outputs
from wmr_gym.benchmark.policies import assign_control_periods

#: The task as the ``ppo`` recipe of ``wmr-train`` trains it (``train/recipes/ppo.yml``): the
#: goal in the robot's frame in the observation, and a 100 ms period. RLlib has no reward
#: normalisation (the recipe's VecNormalize), so the reward weights are a tenth of the
#: defaults: returns of tens, not hundreds, for the value function to fit.
ENV_CONFIG = {
    "control_period": 0.1,
    "tau": 30.0,
    "reference": "centre",
    "start_half_width": 5.0,
    "include_body_goal": True,
    "reward": {"shaping": 1.0, "success": 0.1, "effort": 0.001, "exit": 1.0},
}


def parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--iterations", type=int, default=10_000, help="PPO training iterations, at most")
    p.add_argument("--time-budget-min", type=float, default=20.0, help="stop after the iteration that passes it")
    p.add_argument("--env-runners", type=int, default=2, help="env runners (Ray actors)")
    p.add_argument("--envs-per-runner", type=int, default=64, help="envs in each env runner's batch")
    p.add_argument("--train-batch", type=int, default=4096, help="env steps per iteration")
    p.add_argument("--episodes", type=int, default=100, help="benchmark episodes (random suite)")
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--sync", action="store_true", help="RLlib's default SYNC vectorization")
    p.add_argument("--address", default=None, help="Ray cluster address (default: a local Ray)")
    p.add_argument("--out", type=Path, default=Path("out/rllib-ppo"))
    p.add_argument("--quick", action="store_true", help="a smoke run: 2 small iterations, 8 episodes")
    return p


def config(args: argparse.Namespace) -> PPOConfig:
    """PPO on the registered id with RL Zoo-like values (the ``ppo`` recipe's)."""
    mode = gym.VectorizeMode.SYNC if args.sync else gym.VectorizeMode.VECTOR_ENTRY_POINT
    hidden = [32] if args.quick else [256, 256]
    return (
        PPOConfig()
        .environment(wmr_gym.ENV_ID, env_config=dict(ENV_CONFIG))
        .env_runners(
            num_env_runners=args.env_runners,
            num_envs_per_env_runner=args.envs_per_runner,
            gym_env_vectorize_mode=mode,
        )
        .training(
            train_batch_size_per_learner=args.train_batch,
            minibatch_size=min(256, args.train_batch),
            num_epochs=1 if args.quick else 10,
            lr=3e-4,
            gamma=0.99,
            lambda_=0.95,
            clip_param=0.2,
            # RLlib clips the value loss at 10 by default; returns here reach hundreds
            vf_clip_param=1e4,
        )
        .rl_module(model_config=DefaultModelConfig(fcnet_hiddens=hidden))
        .debugging(seed=args.seed)
    )


def main(argv: list[str] | None = None) -> None:
    args = parser().parse_args(argv)
    if args.quick:
        args.iterations, args.train_batch, args.episodes = 2, 512, 8
        args.time_budget_min = float("inf")
        args.envs_per_runner = min(args.envs_per_runner, 4)
    if min(args.iterations, args.env_runners, args.envs_per_runner, args.train_batch, args.episodes) < 1:
        raise SystemExit("--iterations, --env-runners, --envs-per-runner, --train-batch and --episodes must be positive")
    if not args.time_budget_min > 0:
        raise SystemExit("--time-budget-min must be positive")

    ray.init(address=args.address, include_dashboard=False)
    wmr_gym.rllib.register()
    algo = config(args).build_algo()
    started = time.perf_counter()
    try:
        for i in range(1, args.iterations + 1):
            r = algo.train()["env_runners"]
            ret = r.get("episode_return_mean", float("nan"))
            # an iteration of fewer env steps than an episode may end none
            ended = f"episode return {ret:.2f}" if ret == ret else "no episode ended"
            print(
                f"iteration {i}: {r['num_env_steps_sampled_lifetime']:.0f} env steps, {ended}, "
                f"{time.perf_counter() - started:.0f} s",
                flush=True,
            )
            if time.perf_counter() - started > 60 * args.time_budget_min:
                break
        placed = algo.env_runner_group.foreach_env_runner(
            wmr_gym.rllib.describe_env_runner, local_env_runner=False
        )
        for p in placed:
            print(f"env runner pid {p['pid']} on {p['host']}: server pid {sorted(set(p['server_pids']))}")
        policy_dir = wmr_gym.rllib.save_policy(algo, args.out / "policy", ENV_CONFIG)
    finally:
        algo.stop()
        ray.shutdown()
    print(f"saved the policy to {policy_dir}/")

    suite = build_suite("random", episodes=args.episodes, seed=args.seed + 1000, tau=ENV_CONFIG["tau"])
    policies = resolve_all([f"rllib:{policy_dir}", "pi", "stc"], seed=args.seed)
    assign_control_periods(policies, None)
    bench = run_benchmark([suite], policies, seed=args.seed, num_envs=min(64, args.episodes), progress=False)
    print(bench.report())
    files = write_outputs(bench, args.out / "benchmark", plots=not args.quick)
    print(f"wrote {len(files)} files to {args.out / 'benchmark'}/")


if __name__ == "__main__":
    main()
