"""RLlib's fault tolerance over wmr-gym: an env runner killed with -9 mid-sample is restarted
and reattaches to the node's server; a killed server is replaced and the env runners recover.

The kill comes from inside the sampling (a callback of env runner 1 at its 120th env step,
in the second training iteration), once: a marker file keeps the restarted env runner from
doing it again.
"""

from __future__ import annotations

import os
import signal
import sys
import time
from pathlib import Path
from typing import Any, Callable

import pytest
import ray.cloudpickle
from rllib_helpers import TRAIN_BATCH, alive, ppo_config, runners

import wmr_gym.rllib

ray.cloudpickle.register_pickle_by_value(sys.modules[__name__])  # callbacks reach workers

#: The env step of env runner 1 (counted over its 4 envs) at which it kills: in iteration 2.
KILL_AT = 120


def kill_once(marker: Path, target: Callable[[Any], int]) -> Callable[..., None]:
    """An on_episode_step callback: env runner 1, at its KILL_AT-th env step, SIGKILLs the
    process `target(env_runner)` names, the first time only (it creates `marker`)."""

    def on_episode_step(*, env_runner: Any, **_: Any) -> None:
        if env_runner.worker_index != 1:
            return
        n = getattr(env_runner, "_wmr_test_steps", 0) + 1
        env_runner._wmr_test_steps = n
        if n == KILL_AT:
            try:
                os.close(os.open(marker, os.O_CREAT | os.O_EXCL))
            except FileExistsError:
                return  # the restarted env runner
            os.kill(target(env_runner), signal.SIGKILL)

    return on_episode_step


def own_pid(env_runner: Any) -> int:
    return os.getpid()


def server_pid(env_runner: Any) -> int:
    return wmr_gym.rllib.server_pids(env_runner.env)[0]


def train_through_the_kill(algo: Any, marker: Path) -> list[dict[str, Any]]:
    """Trains until the kill has happened and both env runners have been back for 2
    iterations (an iteration may find none healthy while RLlib restarts them); at most 3 min."""
    results: list[dict[str, Any]] = []
    back = 0
    deadline = time.monotonic() + 180.0
    while back < 2 and time.monotonic() < deadline:
        results.append(algo.train())
        if marker.exists() and algo.env_runner_group.num_healthy_remote_workers() == 2:
            back += 1
    assert marker.exists(), "the callback never killed"
    assert back == 2, f"the env runners were not back within 3 min ({len(results)} iterations)"
    return results


def assert_training_went_on(results: list[dict[str, Any]]) -> None:
    """Every iteration returned; the sampled steps never went back, and the last iteration
    sampled a whole batch again."""
    steps = [r["env_runners"]["num_env_steps_sampled_lifetime"] for r in results]
    assert all(b >= a for a, b in zip(steps, steps[1:])), steps
    assert steps[-1] - steps[-2] == TRAIN_BATCH, steps
    assert results[-1]["learners"]["default_policy"]["num_module_steps_trained"] > 0


def test_an_env_runner_killed_mid_sample_is_restarted_and_reattaches(
    local_ray: None, tmp_path: Path
) -> None:
    marker = tmp_path / "killed"
    wmr_gym.rllib.register()
    algo = ppo_config(on_episode_step=kill_once(marker, own_pid)).build_algo()
    try:
        before = runners(algo)
        results = train_through_the_kill(algo, marker)
        after = runners(algo)
        restarts = algo.env_runner_group.num_remote_worker_restarts()
    finally:
        algo.stop()
    assert restarts >= 1
    assert_training_went_on(results)
    # env runner 1 is a new process, and its envs are on the same server as before
    (server,) = {pid for p in before for pid in p["server_pids"]}
    assert len(after) == 2 and {p["pid"] for p in after} != {p["pid"] for p in before}
    assert {pid for p in after for pid in p["server_pids"]} == {server}
    assert alive(server)


@pytest.mark.parametrize("in_place", [False, True], ids=["restart-env-runners", "recreate-envs"])
def test_a_killed_server_is_replaced_and_the_env_runners_recover(
    local_ray: None, tmp_path: Path, in_place: bool
) -> None:
    # restart-env-runners: RLlib's default; the failed sample ends the env runner, Ray
    # restarts it. recreate-envs: restart_failed_sub_environments, the env runner rebuilds
    # its envs itself and goes on.
    marker = tmp_path / "killed"
    wmr_gym.rllib.register()
    config = ppo_config(on_episode_step=kill_once(marker, server_pid))
    algo = config.fault_tolerance(restart_failed_sub_environments=in_place).build_algo()
    try:
        before = runners(algo)
        results = train_through_the_kill(algo, marker)
        after = runners(algo)
    finally:
        algo.stop()
    (old,) = {pid for p in before for pid in p["server_pids"]}
    assert not alive(old)
    # both env runners' envs (they raised ServerDied) are on one new server
    new = {pid for p in after for pid in p["server_pids"]}
    assert len(after) == 2 and len(new) == 1 and old not in new and alive(new.pop())
    same = {p["pid"] for p in after} == {p["pid"] for p in before}
    assert same == in_place, (before, after)
    assert_training_went_on(results)
