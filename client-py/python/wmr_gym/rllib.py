"""Ray RLlib on wmr-gym: an env creator, its registration, and where each env runner runs.

Needs the ``rllib`` extra (``pip install "wmr-gym[rllib]"``: ``ray[rllib]`` and torch)::

    import gymnasium as gym
    from ray.rllib.algorithms.ppo import PPOConfig
    import wmr_gym.rllib

    wmr_gym.rllib.register()                       # "WMR/PoseRegulation-v0" for RLlib
    config = (
        PPOConfig()
        .environment("WMR/PoseRegulation-v0", env_config={"control_period": 0.05})
        .env_runners(
            num_env_runners=2,
            num_envs_per_env_runner=64,
            gym_env_vectorize_mode=gym.VectorizeMode.VECTOR_ENTRY_POINT,  # the native batch
        )
    )
    algo = config.build_algo()

RLlib builds each env runner's envs with ``gym.make_vec`` over the creator it finds under
the env name. With ``VECTOR_ENTRY_POINT`` the creator gets ``num_envs`` and returns one
native :class:`~wmr_gym.vector.PoseRegulationVectorEnv` (one server round trip per batch);
with RLlib's default (``SYNC``) Gymnasium's ``SyncVectorEnv`` calls it once per env and
steps the single envs one by one (one round trip per env). The vector env is made with
``NEXT_STEP`` autoreset, the mode RLlib's ``SingleAgentEnvRunner`` assumes (it reads the
observation a step returns for an ended env as that episode's last one). RLlib takes an env
class or a name its registry knows, not a creator function: :func:`register` is the way in
(under another name too: ``register("my-wmr")``, then ``.environment("my-wmr", ...)``).

One server per node: every env runner of a node attaches to the server named by
``$WMR_GYM_SERVER`` (default the per-user ``wmr-gym-u<uid>``) in the node's iceoryx2
namespace (``$WMR_GYM_IPC_ROOT`` / ``$WMR_GYM_IPC_PREFIX``, default per user); the first one
starts it, detached, and it outlives its starter (see :mod:`wmr_gym._launcher`). Env runners
inherit these variables from the node's raylet (the shell of ``ray start``, or the driver for
a local ``ray.init()``); :func:`runtime_env` gives the driver's for a job's ``runtime_env``.
An env runner that RLlib restarts (``fault_tolerance(restart_failed_env_runners=True)``, the
default) opens its envs again and so attaches to the node's server; when that server died
(the envs raise :class:`~wmr_gym.errors.ServerDied`, which fails the env runner's sample),
the first restarted env runner starts a new one and the others attach to it. See
``docs/scale.md``.
"""

from __future__ import annotations

import os
import socket
from typing import Any, Mapping

import gymnasium as gym
from gymnasium.vector import AutoresetMode

from .env import PoseRegulationEnv
from .registration import ENV_ID
from .vector import PoseRegulationVectorEnv

#: The environment variables that place a process's servers: the server name and the
#: iceoryx2 namespace (root folder, file prefix), and the idle grace and request timeout.
PLACEMENT_ENV = (
    "WMR_GYM_SERVER",
    "WMR_GYM_IPC_ROOT",
    "WMR_GYM_IPC_PREFIX",
    "WMR_GYM_SERVER_GRACE_S",
    "WMR_GYM_REQUEST_TIMEOUT_S",
)


def make_env(config: Mapping[str, Any] | None = None) -> gym.Env | gym.vector.VectorEnv:
    """RLlib env creator: one env, or the native vector env when `config` has ``num_envs``.

    `config` is RLlib's ``env_config`` (an ``EnvContext``): the keyword arguments of
    :class:`~wmr_gym.env.PoseRegulationEnv` (task config keys such as ``control_period``,
    ``reset_options``, ``server_name``...). RLlib adds ``num_envs`` when it builds the env
    runner's envs through the vector entry point; the vector env then autoresets on the next
    step (``NEXT_STEP``), as RLlib expects.
    """
    kwargs = dict(config or {})
    num_envs = kwargs.pop("num_envs", None)
    if "autoreset_mode" in kwargs:
        raise ValueError(
            "env_config must not set 'autoreset_mode': RLlib's env runners need NEXT_STEP, "
            "which wmr_gym.rllib.make_env sets"
        )
    if num_envs is None:
        return PoseRegulationEnv(**kwargs)
    return PoseRegulationVectorEnv(num_envs, autoreset_mode=AutoresetMode.NEXT_STEP, **kwargs)


def register(name: str = ENV_ID) -> None:
    """Registers :func:`make_env` with Ray under `name` (default ``WMR/PoseRegulation-v0``),
    so ``PPOConfig().environment(name, env_config=...)`` builds wmr-gym envs on every env
    runner of the cluster. Call it in the driver before building the algorithm."""
    from ray.tune.registry import register_env

    register_env(name, make_env)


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
