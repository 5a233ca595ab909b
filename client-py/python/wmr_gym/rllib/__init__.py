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

from ..registration import ENV_ID
from .env import make_env, register
from .placement import PLACEMENT_ENV, describe_env_runner, runtime_env, server_pids
from .policy import ModulePolicy, load_policy, save_policy

__all__ = [
    "ENV_ID",
    "PLACEMENT_ENV",
    "ModulePolicy",
    "describe_env_runner",
    "load_policy",
    "make_env",
    "register",
    "runtime_env",
    "save_policy",
    "server_pids",
]
