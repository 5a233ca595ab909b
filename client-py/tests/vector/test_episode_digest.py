"""Episodes pinned bit for bit: the single, vector (both autoreset modes) and SB3 envs, on the
server and in process, against digests recorded when the vector env still reset its envs in
Python (one reset and one metrics request per step with ends). The server's autoreset must
serve the very same observations, rewards, flags, final observations and metrics."""

from __future__ import annotations

import hashlib

import gymnasium as gym
import numpy as np
import pytest

import wmr_gym
from wmr_gym.sb3 import SB3VecEnv
from wmr_gym.vector import PoseRegulationVectorEnv, final_metrics

CFG = {"tau": 1.5, "control_period": 0.05, "reference": "centre", "start_half_width": 2.0}
STEPS = 90

#: sha256 prefixes of the runs below, recorded with the Python-side autoreset.
DIGESTS = {
    ("vector", "SameStep"): "570e4a2f8564e377",
    ("vector", "NextStep"): "7e42c4c6ed9fa1bb",
    ("sb3", None): "45b704f888ded8f7",
    ("single", None): "0dc094e76ca40bc4",
}


def _update(h: "hashlib._Hash", *arrays: object) -> None:
    for a in arrays:
        h.update(np.ascontiguousarray(a).tobytes())


def _metrics(h: "hashlib._Hash", m: dict) -> None:
    h.update(repr(sorted(m.items())).encode())


def _vector(mode: str, backend: str, n: int = 5) -> str:
    env = PoseRegulationVectorEnv(n, backend=backend, autoreset_mode=mode, **CFG)
    h = hashlib.sha256()
    try:
        obs, _ = env.reset(seed=123)
        _update(h, obs)
        rng = np.random.default_rng(7)
        for t in range(STEPS):
            if t == 30:  # a reset without a seed right after the ends (NEXT_STEP: while pending)
                _update(h, env.reset()[0])
            if t == 75:  # a new seed for one env only
                _update(h, env.reset(seed=[None, 11] + [None] * (n - 2))[0])
            a = rng.uniform(-1, 1, (n, 2)).astype(np.float32)
            if t % 9 == 4:
                a = wmr_gym.BaselineAction((n, 2), wmr_gym.Mode.STC)
            obs, rew, term, trunc, infos = env.step(a)
            _update(h, obs, rew, term, trunc)
            for i in np.flatnonzero(term | trunc):
                h.update(str(i).encode())
                if "final_obs" in infos:
                    _update(h, infos["final_obs"][i])
                _metrics(h, final_metrics(infos, i))
    finally:
        env.close()
    return h.hexdigest()[:16]


def _sb3(backend: str, n: int = 5) -> str:
    env = SB3VecEnv(n, backend=backend, **CFG)
    h = hashlib.sha256()
    try:
        env.seed(123)
        _update(h, env.reset())
        rng = np.random.default_rng(7)
        for _ in range(STEPS):
            obs, rew, dones, infos = env.step(rng.uniform(-1, 1, (n, 2)).astype(np.float32))
            _update(h, obs, rew, dones)
            for i in np.flatnonzero(dones):
                _update(h, infos[i]["terminal_observation"])
                _metrics(h, infos[i]["metrics"])
                h.update(str(infos[i].get("TimeLimit.truncated")).encode())
    finally:
        env.close()
    return h.hexdigest()[:16]


def _single(backend: str) -> str:
    env = gym.make("WMR/PoseRegulation-v0", backend=backend, max_episode_steps=10_000, **CFG)
    h = hashlib.sha256()
    try:
        obs, _ = env.reset(seed=5)
        _update(h, obs)
        rng = np.random.default_rng(7)
        for _ in range(STEPS):
            obs, r, te, tr, info = env.step(rng.uniform(-1, 1, 2).astype(np.float32))
            _update(h, obs, np.float32(r), te, tr)
            if te or tr:
                _metrics(h, info["metrics"])
                _update(h, env.reset()[0])
    finally:
        env.close()
    return h.hexdigest()[:16]


@pytest.mark.parametrize("backend", ["server", "local"])
@pytest.mark.parametrize("kind", sorted(DIGESTS, key=str))
def test_episodes_are_bit_identical_to_the_python_autoreset(kind: tuple, backend: str) -> None:
    what, mode = kind
    got = _vector(mode, backend) if what == "vector" else _sb3(backend) if what == "sb3" else _single(backend)
    assert got == DIGESTS[kind], f"{what} {mode or ''} on {backend}: the episodes changed"
