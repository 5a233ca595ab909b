"""SB3 PPO end to end: training steps/s with N = 8 envs and the env's share of training time.

Why: what a learner feels is training throughput, where the env competes with the policy's
forward passes and the gradient updates. Each run wraps the VecEnv in :class:`TimedVecEnv`, which
adds up the wall time spent inside reset / step_async / step_wait; the env's share is that time
over the wall time of ``learn``. One untimed rollout first warms torch and the env up.

Torch runs on one intra-op thread (``TORCH_THREADS``) in every configuration: on this 2-core
machine its default of 2 threads collapses as soon as anything else runs (measured under a
parallel build: 63 vs 1263 PPO steps/s), and the env server or subprocesses need a core too.
"""

from __future__ import annotations

import time
from typing import Callable

#: PPO rollout length per env; with N = 8 one rollout is 2048 steps (SB3's default batch of 64,
#: 10 epochs: 320 minibatch updates per rollout).
N_STEPS = 256
#: Torch intra-op threads during training (see the module docstring).
TORCH_THREADS = 1


def _timed_wrapper():
    from stable_baselines3.common.vec_env import VecEnvWrapper

    class TimedVecEnv(VecEnvWrapper):
        """Passes everything through and adds up the seconds spent inside the wrapped env."""

        def __init__(self, venv):
            super().__init__(venv)
            self.env_s = 0.0

        def reset(self):
            t = time.perf_counter()
            try:
                return self.venv.reset()
            finally:
                self.env_s += time.perf_counter() - t

        def step_async(self, actions):
            t = time.perf_counter()
            self.venv.step_async(actions)
            self.env_s += time.perf_counter() - t

        def step_wait(self):
            t = time.perf_counter()
            try:
                return self.venv.step_wait()
            finally:
                self.env_s += time.perf_counter() - t

    return TimedVecEnv


def train(make_venv: Callable[[], object], rollouts: int, seed: int = 0) -> dict:
    """Trains PPO for `rollouts` rollouts (after one warm-up) and returns its figures."""
    import torch
    from stable_baselines3 import PPO

    torch.set_num_threads(TORCH_THREADS)
    venv = _timed_wrapper()(make_venv())
    try:
        model = PPO("MlpPolicy", venv, n_steps=N_STEPS, seed=seed, device="cpu", verbose=0)
        per_rollout = N_STEPS * venv.num_envs
        model.learn(per_rollout)
        venv.env_s = 0.0
        t0 = time.perf_counter()
        model.learn(rollouts * per_rollout, reset_num_timesteps=True)
        total = time.perf_counter() - t0
        steps = rollouts * per_rollout
        return {
            "steps": steps,
            "total_s": total,
            "env_s": venv.env_s,
            "steps_per_s": steps / total,
            "env_share": venv.env_s / total,
            "torch_threads": TORCH_THREADS,
        }
    finally:
        venv.close()


def configurations(n: int) -> dict[str, tuple[str, Callable[[], object]]]:
    """key -> (label, VecEnv factory) for the three compared set-ups."""
    import reference_env as ref

    def dummy():
        from stable_baselines3.common.vec_env import DummyVecEnv

        return DummyVecEnv([ref.ReferenceEnv] * n)

    def subproc():
        from stable_baselines3.common.vec_env import SubprocVecEnv

        return SubprocVecEnv([ref.ReferenceEnv] * n)

    def ours():
        import native
        from wmr_gym.sb3 import SB3VecEnv

        return SB3VecEnv(num_envs=n, **native._kw())

    return {
        "ppo_wmr": ("PPO on wmr-gym SB3 VecEnv", ours),
        "ppo_dummy": ("PPO on DummyVecEnv(pure)", dummy),
        "ppo_subproc": ("PPO on SubprocVecEnv(pure)", subproc),
    }
