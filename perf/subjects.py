"""What the benchmark measures besides wmr-gym: the pure-Python env, its NumPy batch, the
multi-process vector envs over it, and envpool's Pendulum-v1.

Why one place: each subject is built the way a user would build it and stepped with the same
pre-drawn random actions, resetting when an episode ends where the API does not autoreset. A
factory returns ``(step, close)``; :func:`timing.measure` calls ``step`` in its windows.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Callable

import numpy as np

import reference_env as ref

#: A factory returns one call that steps ``n`` envs, and how to release them.
Factory = Callable[[], tuple[Callable[[], object], Callable[[], None]]]

#: Distinct pre-drawn action batches the step calls cycle through.
ACTION_CYCLE = 64


@dataclass
class Subject:
    """One row of the table: a stable key, a group (for ratios and the plot), a label, N."""

    key: str
    group: str
    label: str
    n: int
    factory: Factory


def actions(n: int, dim: int = 2, scale: float = 1.0, seed: int = 0) -> np.ndarray:
    """(ACTION_CYCLE, n, dim) float32 actions uniform in [-scale, scale]."""
    rng = np.random.default_rng(seed)
    return rng.uniform(-scale, scale, (ACTION_CYCLE, n, dim)).astype(np.float32)


def single_env_loop(env) -> tuple[Callable[[], object], Callable[[], None]]:
    """Steps a one-robot gymnasium Env, resetting it when its episode ends."""
    acts = actions(1)[:, 0]
    env.reset(seed=0)
    i = 0

    def step():
        nonlocal i
        i += 1
        _, _, terminated, truncated, _ = env.step(acts[i % ACTION_CYCLE])
        if terminated or truncated:
            env.reset()

    return step, env.close


def batch_loop(step_batch: Callable[[np.ndarray], object], n: int, close, dim: int = 2, scale: float = 1.0):
    """Steps an autoresetting batch of `n` envs with cycled action batches."""
    acts = actions(n, dim, scale)
    i = 0

    def step():
        nonlocal i
        i += 1
        return step_batch(acts[i % ACTION_CYCLE])

    return step, close


def pure_raw():
    return single_env_loop(ref.ReferenceEnv())


def pure_make():
    import gymnasium as gym

    return single_env_loop(gym.make(ref.ENV_ID))


def numpy_vec(n: int, include_reference: bool = True) -> Factory:
    def make():
        from numpy_vector_env import NumpyVectorEnv

        venv = NumpyVectorEnv(n, include_reference=include_reference)
        venv.reset(seed=0)
        return batch_loop(venv.step, n, venv.close)

    return make


def async_vec(n: int) -> Factory:
    def make():
        import gymnasium as gym

        venv = gym.vector.AsyncVectorEnv([ref.ReferenceEnv] * n)
        venv.reset(seed=0)
        return batch_loop(venv.step, n, venv.close)

    return make


def sb3_vec(kind: str, n: int) -> Factory:
    """SB3's DummyVecEnv or SubprocVecEnv over the pure-Python env."""

    def make():
        from stable_baselines3.common.vec_env import DummyVecEnv, SubprocVecEnv

        cls = SubprocVecEnv if kind == "subproc" else DummyVecEnv
        venv = cls([ref.ReferenceEnv] * n)
        venv.seed(0)
        venv.reset()

        def step_batch(a):
            venv.step_async(a)
            return venv.step_wait()

        return batch_loop(step_batch, n, venv.close)

    return make


def envpool_available() -> str | None:
    """None when envpool imports, else why not."""
    try:
        import envpool  # noqa: F401
    except Exception as e:  # noqa: BLE001 - any failure means "not available"
        return f"{type(e).__name__}: {e}"
    return None


def envpool_pendulum(n: int) -> Factory:
    def make():
        import os

        import envpool

        venv = envpool.make(
            "Pendulum-v1", env_type="gymnasium", num_envs=n, batch_size=n, num_threads=min(n, os.cpu_count() or 1), seed=0
        )
        venv.reset()
        return batch_loop(venv.step, n, venv.close, dim=1, scale=2.0)

    return make


#: N of the rows of the config without the reference entries (``include_reference=False``).
NOREF_NS = (1024, 4096)


def reference_subjects(ns: list[int], par_n: int) -> list[Subject]:
    """Rows (1)-(3): pure Python raw and via gym.make, the NumPy batch, multi-process envs."""
    rows = [
        Subject("pure_raw", "pure", "pure-Python env, raw", 1, pure_raw),
        Subject("pure_make", "pure_make", "pure-Python env, gym.make", 1, pure_make),
    ]
    rows += [Subject(f"numpy_{n}", "numpy", "NumPy VectorEnv", n, numpy_vec(n)) for n in ns]
    rows += [
        Subject(f"numpy_noref_{n}", "numpy_noref", "NumPy VectorEnv, no reference entries", n, numpy_vec(n, False))
        for n in NOREF_NS
    ]
    rows.append(Subject(f"async_{par_n}", "async", "gymnasium AsyncVectorEnv(pure)", par_n, async_vec(par_n)))
    return rows


def sb3_subjects(par_n: int) -> list[Subject]:
    """Row (3), SB3 half: SubprocVecEnv (and DummyVecEnv, for the training comparison)."""
    return [
        Subject(f"subproc_{par_n}", "subproc", "SB3 SubprocVecEnv(pure)", par_n, sb3_vec("subproc", par_n)),
        Subject(f"dummy_{par_n}", "dummy", "SB3 DummyVecEnv(pure)", par_n, sb3_vec("dummy", par_n)),
    ]


def envpool_subjects(ns: list[int]) -> list[Subject]:
    """Row (4): envpool Pendulum-v1 (a C++ batched env; a different, simpler task)."""
    return [Subject(f"envpool_{n}", "envpool", "envpool Pendulum-v1", n, envpool_pendulum(n)) for n in ns]
