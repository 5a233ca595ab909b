"""Where RLlib's env runners run and which wmr-gym server their envs use."""

from __future__ import annotations

import os
import socket
from typing import Any

import gymnasium as gym

from ..env import PoseRegulationEnv
from ..vector import PoseRegulationVectorEnv

#: The environment variables that place a process's servers: the server name and the
#: iceoryx2 namespace (root folder, file prefix), and the idle grace and request timeout.
PLACEMENT_ENV = (
    "WMR_GYM_SERVER",
    "WMR_GYM_IPC_ROOT",
    "WMR_GYM_IPC_PREFIX",
    "WMR_GYM_SERVER_GRACE_S",
    "WMR_GYM_REQUEST_TIMEOUT_S",
)


def runtime_env() -> dict[str, Any]:
    """A Ray ``runtime_env`` that hands the driver's wmr-gym placement variables
    (:data:`PLACEMENT_ENV`, those that are set) to every worker: ``ray.init(runtime_env=
    wmr_gym.rllib.runtime_env())``. Only for variables that are right on every node (a
    server name, a grace period); per-node namespaces belong in each node's ``ray start``
    environment instead (``docs/scale.md``)."""
    env = {k: os.environ[k] for k in PLACEMENT_ENV if k in os.environ}
    return {"env_vars": env}


def server_pids(env: Any) -> list[int | None]:
    """The server process id of each sub-env of an env runner's env (RLlib wraps it; a
    native vector env has one session, a ``SyncVectorEnv`` one per env). None for an env
    with no server (the local backend, or closed)."""
    base = env.unwrapped
    if isinstance(base, PoseRegulationVectorEnv):
        return [base.server_pid] * base.num_envs
    if isinstance(base, gym.vector.SyncVectorEnv):
        return [e.unwrapped._session.server_pid for e in base.envs]
    if isinstance(base, PoseRegulationEnv):
        return [base._session.server_pid]
    raise TypeError(f"not a wmr-gym env or vector of them: {type(base).__name__}")


def describe_env_runner(env_runner: Any) -> dict[str, Any]:
    """Where an RLlib env runner runs and which server its envs use: ``pid``, ``host``,
    ``node_id`` (Ray's), ``server_pids``. For ``algo.env_runner_group.foreach_env_runner(
    wmr_gym.rllib.describe_env_runner, local_env_runner=False)``."""
    import ray

    node_id = ray.get_runtime_context().get_node_id() if ray.is_initialized() else None
    env = getattr(env_runner, "env", None)
    return {
        "pid": os.getpid(),
        "host": socket.gethostname(),
        "node_id": node_id,
        "server_pids": [] if env is None else server_pids(env),
    }
