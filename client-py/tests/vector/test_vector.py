"""make_vec's native vector env and the SB3 VecEnv: shapes, autoreset, terminal observations."""

from __future__ import annotations

import gymnasium as gym
import numpy as np
import pytest
from gymnasium.vector import AutoresetMode

import wmr_gym
from wmr_gym.sb3 import SB3VecEnv
from wmr_gym.vector import final_metrics

SHORT = {"tau": 1.0, "control_period": 0.1}  # 10-step episodes


def test_make_vec_is_native_and_autoresets_same_step(backend: str) -> None:
    venv = gym.make_vec("WMR/PoseRegulation-v0", num_envs=3, backend=backend, **SHORT)
    try:
        assert isinstance(venv, wmr_gym.PoseRegulationVectorEnv)
        assert venv.metadata["autoreset_mode"] == AutoresetMode.SAME_STEP
        obs, _ = venv.reset(seed=5)
        assert obs.shape == (3, venv.single_observation_space.shape[0])
        assert venv.observation_space.contains(obs)
        for k in range(10):
            obs, rew, term, trunc, info = venv.step(venv.action_space.sample())
            assert rew.shape == (3,) and term.dtype == bool
        assert term.all() and info["_final_obs"].all()
        assert np.allclose(info["final_obs"][0][4], 0.0)  # time to go 0 at tau
        assert np.allclose(obs[:, 4], 1.0)  # reset observations
        assert final_metrics(info, 1)["steps"] == 10
        assert info["final_info"]["metrics"]["steps"].tolist() == [10, 10, 10], "Gymnasium's batched layout"
        # each env gets its own metrics (fetched together): the final centre error is the
        # distance of its own final observation's position
        for i in range(3):
            m = final_metrics(info, i)
            dist = float(np.hypot(info["final_obs"][i][0], info["final_obs"][i][1]))
            assert m["final_centre_error_m"] == pytest.approx(dist, rel=1e-5, abs=1e-6), i
    finally:
        venv.close()


def test_vector_seeding_is_reproducible(backend: str) -> None:
    def run() -> np.ndarray:
        venv = wmr_gym.PoseRegulationVectorEnv(2, backend=backend, **SHORT)
        try:
            out = [venv.reset(seed=1)[0]]
            for _ in range(25):
                out.append(venv.step(np.full((2, 2), 0.3, dtype=np.float32))[0])
            return np.array(out)
        finally:
            venv.close()

    assert np.array_equal(run(), run())


def test_sb3_vecenv_terminal_observation(backend: str) -> None:
    venv = SB3VecEnv(4, backend=backend, **SHORT)
    try:
        venv.seed(0)
        obs = venv.reset()
        assert obs.shape == (4, venv.observation_space.shape[0])
        for _ in range(10):
            obs, rew, dones, infos = venv.step(np.zeros((4, 2), dtype=np.float32))
        assert dones.all() and rew.dtype == np.float32
        for i in range(4):
            assert infos[i]["TimeLimit.truncated"] is False
            assert infos[i]["terminal_observation"].shape == obs[i].shape
            assert infos[i]["metrics"]["steps"] == 10
        assert np.allclose(obs[:, 4], 1.0)
    finally:
        venv.close()



def _episodes(mode: str, backend: str, steps: int) -> list[list[tuple[np.ndarray, float]]]:
    """Runs 3 envs under `mode` with a deterministic policy of the observation; returns each
    env's finished episodes as lists of (observation, reward) pairs, the reset observation
    first (reward nan). A NEXT_STEP env's step after an episode end is its reset."""
    venv = gym.make_vec(
        "WMR/PoseRegulation-v0", num_envs=3, backend=backend, autoreset_mode=mode, **SHORT
    )
    try:
        assert venv.metadata["autoreset_mode"] == AutoresetMode(mode)
        obs, _ = venv.reset(seed=11)
        current = [[(obs[i].copy(), np.nan)] for i in range(3)]
        done_eps: list[list[tuple[np.ndarray, float]]] = [[] for _ in range(3)]
        restart = np.zeros(3, bool)
        for _ in range(steps):
            action = np.clip(-obs[:, :2], -1, 1).astype(np.float32)
            action[restart] = np.nan  # ignored by NEXT_STEP: must not reach the server
            obs, rew, term, trunc, info = venv.step(action)
            for i in range(3):
                if restart[i]:
                    assert rew[i] == 0.0 and not term[i] and not trunc[i]
                    assert not info["_applied_action"][i], "no command was applied at a reset"
                    assert "start" in venv.unwrapped.episode_info(i)  # the reset info
                    current[i] = [(obs[i].copy(), np.nan)]
                    continue
                last = info["final_obs"][i] if mode == "SameStep" and term[i] else obs[i]
                current[i].append((np.array(last), float(rew[i])))
                if term[i] or trunc[i]:
                    if mode == "NextStep":
                        assert info["_metrics"][i] and info["metrics"]["steps"][i] == 10
                    done_eps[i].append(current[i])
                    current[i] = [(obs[i].copy(), np.nan)]
            restart = (term | trunc) if mode == "NextStep" else np.zeros(3, bool)
        return done_eps
    finally:
        venv.close()


def test_next_step_autoreset_serves_the_same_episodes_as_same_step(backend: str) -> None:
    # RLlib's env runners need NEXT_STEP: the step that ends an episode returns its last
    # observation, the next one (action ignored) the reset observation. The episodes must be
    # exactly those of SAME_STEP: same seeds, and the ignored step leaves no trace.
    same = _episodes("SameStep", backend, 33)  # 3 episodes of 10 steps
    nxt = _episodes("NextStep", backend, 35)  # the same 3, plus 2 reset steps
    for i in range(3):
        assert len(same[i]) == len(nxt[i]) == 3
        for ep_s, ep_n in zip(same[i], nxt[i]):
            assert len(ep_s) == len(ep_n) == 11
            for (o_s, r_s), (o_n, r_n) in zip(ep_s, ep_n):
                np.testing.assert_array_equal(o_s, o_n)
                np.testing.assert_equal(r_s, r_n)
    # the episodes differ from env to env and from one episode to the next
    assert not np.array_equal(nxt[0][0][0][0], nxt[0][1][0][0])
    assert not np.array_equal(nxt[0][0][0][0], nxt[1][0][0][0])


def test_autoreset_mode_is_checked() -> None:
    with pytest.raises(ValueError, match="autoreset_mode must be"):
        wmr_gym.PoseRegulationVectorEnv(2, backend="local", autoreset_mode="Disabled")
    with pytest.raises(ValueError, match="autoreset_mode must be"):
        wmr_gym.PoseRegulationVectorEnv(2, backend="local", autoreset_mode="sometimes")


def test_episode_seeds_are_each_envs_own_generator_draws_one_by_one() -> None:
    """The vector env draws episode seeds in blocks; they must be exactly the seeds of one
    draw per episode from each env's generator (seeded s + i), whichever envs end together,
    and a reseed must start the env's stream afresh."""
    from wmr_gym import _core

    n = 5
    venv = wmr_gym.PoseRegulationVectorEnv(n, backend="local", **SHORT)
    try:
        venv.reset(seed=100)  # draws two seeds per env: its episode's and the next (ahead)
        ref = [np.random.default_rng(100 + i) for i in range(n)]
        for r in ref:
            r.integers(0, _core.SEED_BOUND, size=2)
        pick = np.random.default_rng(0)
        for k in range(120):  # several blocks per env, irregular subsets
            idx = np.flatnonzero(pick.random(n) < 0.6).astype(np.uint32)
            if k == 50:
                # reseeds env 1 (two draws); the others start the episode drawn ahead (one)
                venv.reset_each([None, 7, None, None, None], [{}] * n)
                ref[1] = np.random.default_rng(7)
                ref[1].integers(0, _core.SEED_BOUND)
                for r in ref:
                    r.integers(0, _core.SEED_BOUND)
            got = venv._seeds(idx)
            want = [ref[i].integers(0, _core.SEED_BOUND) for i in idx]
            assert got.dtype == np.uint64 and [int(g) for g in got] == [int(w) for w in want], k
    finally:
        venv.close()
