"""A simulated 2-node Ray cluster (``ray.cluster_utils.Cluster``): an env runner on each
node, each node with a wmr-gym server of its own in its own iceoryx2 namespace, started by
the node's first env runner; PPO trains over both.

Both simulated nodes run on this machine, so each gets its namespace (file prefix) and
server name through its raylet's environment, as ``ray start`` on a real node would from
its shell (``docs/scale.md``); env runners inherit it from their raylet.
"""

from __future__ import annotations

import os
import sys
from typing import Any, Iterator

import pytest
import ray
import ray.cloudpickle
from ray.cluster_utils import Cluster
from rllib_helpers import TRAIN_BATCH, alive, ppo_config

import wmr_gym.rllib

ray.cloudpickle.register_pickle_by_value(sys.modules[__name__])


def node_env(i: int) -> dict[str, str]:
    """Node `i`'s wmr-gym placement: a server name and an iceoryx2 file prefix of its own
    (inside the test run's namespace root, so the run's clean-up removes them)."""
    base = os.environ.get("WMR_GYM_IPC_PREFIX", "wmr_test_")
    return {
        "WMR_GYM_SERVER": f"{os.environ['WMR_GYM_SERVER']}-node{i}",
        "WMR_GYM_IPC_PREFIX": f"{base}n{i}_",
    }


@pytest.fixture
def two_nodes() -> Iterator[Cluster]:
    """A head and a worker node of 1 CPU each; the driver connects to it."""
    cluster = Cluster(
        initialize_head=True,
        head_node_args={"num_cpus": 1, "include_dashboard": False, "env_vars": node_env(0)},
    )
    try:
        cluster.add_node(num_cpus=1, env_vars=node_env(1))
        ray.init(address=cluster.address, log_to_driver=False)
        cluster.wait_for_nodes()
        yield cluster
    finally:
        ray.shutdown()
        cluster.shutdown()


def placement(env_runner: Any) -> dict[str, Any]:
    """Where an env runner runs, and the placement variables it sees."""
    out = wmr_gym.rllib.describe_env_runner(env_runner)
    out["server_name"] = os.environ.get("WMR_GYM_SERVER")
    return out


def test_env_runners_on_two_nodes_each_use_their_nodes_server(two_nodes: Cluster) -> None:
    assert len([n for n in ray.nodes() if n["Alive"]]) == 2
    wmr_gym.rllib.register()
    # one CPU per env runner and per node: one env runner on each node
    config = ppo_config().env_runners(num_cpus_per_env_runner=1)
    algo = config.build_algo()
    try:
        results = [algo.train() for _ in range(2)]
        placed = algo.env_runner_group.foreach_env_runner(placement, local_env_runner=False)
    finally:
        algo.stop()
    assert results[-1]["env_runners"]["num_env_steps_sampled_lifetime"] == 2 * TRAIN_BATCH
    assert len(placed) == 2
    assert len({p["node_id"] for p in placed}) == 2, "both env runners on one node"
    # each node's env runner sees its node's server name, and its envs use one server
    names = {p["server_name"] for p in placed}
    assert names == {node_env(0)["WMR_GYM_SERVER"], node_env(1)["WMR_GYM_SERVER"]}
    servers = [set(p["server_pids"]) for p in placed]
    assert all(len(s) == 1 for s in servers)
    (a,), (b,) = servers
    assert a != b and alive(a) and alive(b)
