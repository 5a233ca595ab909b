"""This project's side of the benchmark: wmr-gym's four Python entry points, imported lazily.

Why lazy: the benchmark must run before the client lands (it then prints "not available" rows)
and fill in by itself once ``import wmr_gym`` works. Entry points measured, as a user calls them:

* the raw native session ``wmr_gym._core.Session`` (``step(actions f32 (K, 2), modes u8 (K,))``
  returning six arrays: obs (K, 13), reward f32, terminated, truncated, applied (K, 2), success),
  resetting finished envs itself, as the raw API leaves that to the caller; at N = 1 through its
  one-env call ``step1(action f32 (2,))`` (obs, reward, terminated, truncated, applied, success),
  the call a one-env user (and ``gym.make``'s env) makes;
* ``gym.make("WMR/PoseRegulation-v0")``, ``gym.make_vec(..., num_envs=N)`` and
  ``wmr_gym.sb3.SB3VecEnv(num_envs=N)``;
* when the native module has it, the in-process backend ``Session.local`` (no IPC at all).

``perf.py --backend local`` runs all four entry points on the in-process backend instead of the
server (``backend="local"`` of the client): what the Python layers cost without the transport.
"""

from __future__ import annotations

import os
from typing import Callable

import numpy as np

from subjects import ACTION_CYCLE, NOREF_NS, Subject, actions, batch_loop, single_env_loop

ENV_ID = "WMR/PoseRegulation-v0"

#: "server" (the default: what users run) or "local" (in-process, see the module docstring).
BACKEND = "server"


def _kw() -> dict:
    """Constructor keywords selecting the backend; none for the default, so that path does not
    depend on the keyword existing."""
    return {} if BACKEND == "server" else {"backend": BACKEND}


def availability() -> str | None:
    """None when ``wmr_gym`` imports, else the reason."""
    try:
        import wmr_gym  # noqa: F401
    except Exception as e:  # noqa: BLE001 - any failure means "not available"
        return f"{type(e).__name__}: {e}"
    return None


def open_raw(n: int):
    """A raw native session of `n` envs on the default server, started if needed. Returns the
    session and a close function."""
    import wmr_gym
    from wmr_gym import _core

    if BACKEND == "local":
        session = _core.Session.local(n, {})
        return session, session.close
    launcher = getattr(wmr_gym, "_launcher", None)
    if launcher is not None and hasattr(launcher, "open_session"):
        session = launcher.open_session(None, n, {})
        return session, session.close
    session = _core.Session(_core.default_server_name(), n, {})
    return session, session.close


def _raw_batch(session, n: int, close):
    """Step loop over a raw session: reset at start and wherever an episode ended."""
    idx_all = np.arange(n, dtype=np.uint32)
    session.reset(idx_all, np.arange(n, dtype=np.uint64), [None] * n)
    modes = np.zeros(n, dtype=np.uint8)
    seed = [n]

    def step_batch(a):
        out = session.step(a, modes)  # (obs, reward, terminated, truncated, applied, success)
        done = out[2] | out[3]
        if done.any():
            idx = idx_all[done]
            seeds = np.arange(seed[0], seed[0] + idx.size, dtype=np.uint64)
            seed[0] += idx.size
            session.reset(idx, seeds, [None] * idx.size)
        return out

    return batch_loop(step_batch, n, close)


def _raw_one(session, close):
    """Step loop over a raw one-env session through its one-env call (`step1`, what
    ``gym.make``'s env calls), reset when the episode ends."""
    session.reset(np.zeros(1, dtype=np.uint32), np.zeros(1, dtype=np.uint64), [None], False)
    # one (2,) array per action, made before timing: indexing a (64, 2) array in the loop would
    # build a NumPy view per call (~0.12 us, a third of what this row adds to the bare round trip)
    acts = list(actions(1)[:, 0])
    seed = np.ones(1, dtype=np.uint64)
    first = np.zeros(1, dtype=np.uint32)
    i = 0

    def step():
        nonlocal i
        i += 1
        out = session.step1(acts[i % ACTION_CYCLE])  # (obs, reward, terminated, truncated, ...)
        if out[2] or out[3]:
            seed[0] += 1
            session.reset(first, seed, [None], False)
        return out

    return step, close


def raw(n: int):
    def make():
        session, close = open_raw(n)
        return _raw_one(session, close) if n == 1 else _raw_batch(session, n, close)

    return make


def local(n: int):
    def make():
        from wmr_gym import _core

        session = _core.Session.local(n, {})
        return _raw_batch(session, n, session.close)

    return make


def gym_make():
    import gymnasium as gym

    import wmr_gym  # noqa: F401 - registers the id

    return single_env_loop(gym.make(ENV_ID, **_kw()))


def make_vec(n: int, **config):
    def make():
        import gymnasium as gym

        import wmr_gym  # noqa: F401

        venv = gym.make_vec(ENV_ID, num_envs=n, **_kw(), **config)
        venv.reset(seed=0)
        return batch_loop(venv.step, n, venv.close)

    return make


def sb3(n: int):
    def make():
        from wmr_gym.sb3 import SB3VecEnv

        venv = SB3VecEnv(num_envs=n, **_kw())
        venv.reset()

        def step_batch(a):
            venv.step_async(a)
            return venv.step_wait()

        return batch_loop(step_batch, n, venv.close)

    return make


def has_local() -> bool:
    try:
        from wmr_gym import _core
    except Exception:  # noqa: BLE001
        return False
    return hasattr(_core.Session, "local")


def subjects(ns: list[int]) -> list[Subject]:
    """Row (5): every wmr-gym entry point at the same N list (gym.make at N = 1)."""
    tag = "" if BACKEND == "server" else f" [{BACKEND}]"
    rows = [Subject(f"wmr_raw_{n}", "wmr_raw", "wmr-gym raw native session" + tag, n, raw(n)) for n in ns]
    rows.append(Subject("wmr_make", "wmr_make", "wmr-gym gym.make" + tag, 1, gym_make))
    rows += [Subject(f"wmr_vec_{n}", "wmr_vec", "wmr-gym make_vec" + tag, n, make_vec(n)) for n in ns]
    rows += [
        Subject(f"wmr_vec_noref_{n}", "wmr_vec_noref", "wmr-gym make_vec, no reference entries" + tag, n,
                make_vec(n, include_reference=False))
        for n in NOREF_NS
    ]
    rows += [Subject(f"wmr_sb3_{n}", "wmr_sb3", "wmr-gym SB3 VecEnv" + tag, n, sb3(n)) for n in ns]
    if has_local() and BACKEND == "server":
        rows += [Subject(f"wmr_local_{n}", "wmr_local", "wmr-gym in-process session (no IPC)", n, local(n)) for n in (1, 1024)]
    return rows


def server_pid() -> int | None:
    """Process id of the wmr-gym server in use: the one the launcher started, or else the first
    process whose command line is a wmr-gym server's ``serve``."""
    try:
        from wmr_gym import _launcher

        pid = _launcher.spawned_pid()
        if pid:
            return int(pid)
    except Exception:  # noqa: BLE001
        pass
    me = os.getpid()
    for entry in os.listdir("/proc"):
        if not entry.isdigit() or int(entry) == me:
            continue
        try:
            with open(f"/proc/{entry}/cmdline", "rb") as f:
                argv = f.read().split(b"\0")
        except OSError:
            continue
        text = b" ".join(argv)
        if b"serve" in argv and (b"wmr-server" in text or b"wmr_gym.server" in text):
            return int(entry)
    return None


def cpu_seconds(pid: int) -> float:
    """utime + stime of a process, in seconds (/proc/<pid>/stat fields 14 and 15)."""
    with open(f"/proc/{pid}/stat") as f:
        fields = f.read().rsplit(")", 1)[1].split()
    return (int(fields[11]) + int(fields[12])) / os.sysconf("SC_CLK_TCK")


def step_fn_for_cpu() -> tuple[Callable[[], object], Callable[[], None]]:
    """A one-env raw session step, for the server-CPU measurement."""
    return raw(1)()
