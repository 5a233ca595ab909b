"""RLlib PPO on wmr-gym in a local Ray: trains, on the native batch or RLlib's default
vectorization, with the right episode boundaries and one server for the node."""

from __future__ import annotations

import os
import sys
from typing import Any

import gymnasium as gym
import numpy as np
import pytest
import ray.cloudpickle
from gymnasium.vector import AutoresetMode
from rllib_helpers import SHORT, TRAIN_BATCH, alive, ppo_config, runners

import wmr_gym
import wmr_gym.rllib

ray.cloudpickle.register_pickle_by_value(sys.modules[__name__])  # callbacks reach workers

EPISODE_STEPS = round(SHORT["tau"] / SHORT["control_period"])


def check_episode_bounds(*, episode: Any, metrics_logger: Any, **_: Any) -> None:
    """on_episode_end: 1.0 when the episode RLlib recorded is one whole episode of the env,
    its reset observation first (time to go 1) and its last at tau (time to go 0); else 0.0.
    A vector env whose autoreset RLlib misreads records the next episode's first observation
    as the last one."""
    obs = np.asarray(episode.get_observations())
    ok = len(obs) == EPISODE_STEPS + 1 and np.isclose(obs[0][4], 1.0) and np.isclose(obs[-1][4], 0.0)
    metrics_logger.log_value("wmr_episode_bounds_ok", float(ok), reduce="min")


def describe_envs(env_runner: Any) -> dict[str, Any]:
    """The type and autoreset mode of an env runner's vector env."""
    base = env_runner.env.unwrapped
    return {"type": type(base).__name__, "autoreset": str(base.metadata.get("autoreset_mode"))}


def placement_env(env_runner: Any) -> dict[str, str | None]:
    """The wmr-gym placement variables an env runner's process sees."""
    return {k: os.environ.get(k) for k in wmr_gym.rllib.PLACEMENT_ENV}


def weights(algo: Any) -> list[np.ndarray]:
    return [p.detach().cpu().numpy().copy() for p in algo.get_module().parameters()]


def test_ppo_trains_on_the_registered_id_with_native_vector_envs(local_ray: None) -> None:
    wmr_gym.rllib.register()  # "WMR/PoseRegulation-v0" for RLlib
    algo = ppo_config(on_episode_end=check_episode_bounds).build_algo()
    try:
        before = weights(algo)
        results = [algo.train() for _ in range(2)]
        after = weights(algo)
        envs = algo.env_runner_group.foreach_env_runner(describe_envs, local_env_runner=False)
        seen = algo.env_runner_group.foreach_env_runner(placement_env, local_env_runner=False)
        placed = runners(algo)
    finally:
        algo.stop()
    # the env runners inherit the driver's server name and iceoryx2 namespace (test.sh sets it)
    assert os.environ.get("WMR_GYM_SERVER")  # set by tests/conftest.py
    assert seen == [placement_env(None)] * 2
    r = results[-1]["env_runners"]
    assert r["num_env_steps_sampled_lifetime"] == 2 * TRAIN_BATCH
    assert r["episode_len_mean"] == EPISODE_STEPS
    assert r["wmr_episode_bounds_ok"] == 1.0
    assert np.isfinite(r["episode_return_mean"])
    assert results[-1]["learners"]["default_policy"]["num_module_steps_trained_lifetime"] > 0
    assert any(not np.array_equal(a, b) for a, b in zip(before, after)), "PPO changed no weight"
    # the native batch: one vector env (one session) per env runner, NEXT_STEP autoreset
    assert envs == [{"type": "PoseRegulationVectorEnv", "autoreset": str(AutoresetMode.NEXT_STEP)}] * 2
    # one server for the node: both env runners' envs on the same, running server
    servers = {pid for p in placed for pid in p["server_pids"]}
    assert len(placed) == 2 and len({p["pid"] for p in placed}) == 2
    assert len(servers) == 1 and alive(servers.pop())


def test_ppo_trains_on_rllib_default_vectorization(local_ray: None) -> None:
    # registered under a name of our own; RLlib's SYNC vectorization calls make_env per env
    wmr_gym.rllib.register("wmr-test-sync")
    algo = ppo_config(
        env="wmr-test-sync", native=False, on_episode_end=check_episode_bounds
    ).build_algo()
    try:
        result = algo.train()
        envs = algo.env_runner_group.foreach_env_runner(describe_envs, local_env_runner=False)
        placed = runners(algo)
    finally:
        algo.stop()
    r = result["env_runners"]
    assert r["num_env_steps_sampled_lifetime"] == TRAIN_BATCH
    assert r["episode_len_mean"] == EPISODE_STEPS and r["wmr_episode_bounds_ok"] == 1.0
    assert [e["type"] for e in envs] == ["SyncVectorEnv"] * 2
    # 4 single envs (4 sessions) per env runner, all on the node's one server
    assert all(len(p["server_pids"]) == 4 for p in placed)
    assert len({pid for p in placed for pid in p["server_pids"]}) == 1


def test_make_env_builds_single_and_vector_envs() -> None:
    single = wmr_gym.rllib.make_env({"backend": "local", **SHORT})
    vec = wmr_gym.rllib.make_env({"backend": "local", "num_envs": 3, **SHORT})
    try:
        assert isinstance(single, wmr_gym.PoseRegulationEnv)
        assert isinstance(vec, wmr_gym.PoseRegulationVectorEnv) and vec.num_envs == 3
        assert vec.metadata["autoreset_mode"] == AutoresetMode.NEXT_STEP
        assert vec.single_observation_space == single.observation_space
    finally:
        single.close()
        vec.close()
    with pytest.raises(ValueError, match="must not set 'autoreset_mode'.*NEXT_STEP"):
        wmr_gym.rllib.make_env({"num_envs": 2, "autoreset_mode": "SameStep"})


def test_runtime_env_hands_the_set_placement_variables_on(monkeypatch: pytest.MonkeyPatch) -> None:
    for k in wmr_gym.rllib.PLACEMENT_ENV:
        monkeypatch.delenv(k, raising=False)
    monkeypatch.setenv("WMR_GYM_SERVER", "run-a")
    monkeypatch.setenv("WMR_GYM_SERVER_GRACE_S", "120")
    assert wmr_gym.rllib.runtime_env() == {
        "env_vars": {"WMR_GYM_SERVER": "run-a", "WMR_GYM_SERVER_GRACE_S": "120"}
    }
    with pytest.raises(TypeError, match="not a wmr-gym env"):
        wmr_gym.rllib.server_pids(gym.make("CartPole-v1"))
