"""wmr-gym: Gymnasium environments for fixed-time pose regulation of a perturbed wheeled
mobile robot, simulated by a Rust server over iceoryx2 shared memory.

Quick start::

    import gymnasium as gym
    import wmr_gym  # registers the ids

    env = gym.make("WMR/PoseRegulation-v0")
    obs, info = env.reset(seed=0)
    obs, reward, terminated, truncated, info = env.step(env.action_space.sample())

    venv = gym.make_vec("WMR/PoseRegulation-v0", num_envs=8)   # one round trip per batch
    from wmr_gym.sb3 import SB3VecEnv                          # Stable-Baselines3 VecEnv
    from wmr_gym.baselines import PI, STC                      # the paper's controllers

A shared server is started on first use unless one already answers on the name; it exits by
itself once no client has been connected for its idle grace period; see :mod:`wmr_gym._launcher`.

Registered ids (see :mod:`wmr_gym.registration`):

- ``WMR/PoseRegulation-v0``: the training task (random starts and goals, a constant d drawn per episode);
- ``WMR/PoseRegulationGoal-v0``: the same with Dict observations, for HER;
- ``WMR/Paper-<case>-v0``: the paper's eight cases (6000 steps at 5 ms);
"""

from __future__ import annotations

from . import _core
from . import variants as _variants
from .env import PoseRegulationEnv
from .errors import (
    RequestError,
    ServerDied,
    ServerError,
    ServerTimeout,
    ServerUnavailable,
    WmrError,
)
from .modes import BaselineAction, Mode
from .registration import ENV_ID, GOAL_ENV_ID, PAPER_CASES, paper_id, register_all
from .vector import PoseRegulationVectorEnv

__doc__ = (__doc__ or "") + _variants.listing() + "\n"

__version__: str = _core.__version__
PROTOCOL_VERSION: int = _core.PROTOCOL_VERSION
#: Names of the metrics of a finished episode (``info["metrics"]``), as the server reports them;
#: ``final_point_error_m`` and ``tracking_mse_m2`` are None for an episode that never planned
#: its reference (see ``PoseRegulationEnv``, "Planning").
METRIC_NAMES: tuple[str, ...] = tuple(_core.METRIC_NAMES)

register_all()

__all__ = [
    "PoseRegulationEnv",
    "PoseRegulationVectorEnv",
    "BaselineAction",
    "Mode",
    "WmrError",
    "RequestError",
    "ServerDied",
    "ServerTimeout",
    "ServerError",
    "ServerUnavailable",
    "ENV_ID",
    "GOAL_ENV_ID",
    "PAPER_CASES",
    "paper_id",
    "PROTOCOL_VERSION",
    "METRIC_NAMES",
]
