"""What a learned model observes, built from the benchmark env's flat observations.

The benchmark steps the flat vector env for every policy (same episodes, same metrics). A
model trained on the flat env takes those observations as they are; one trained on the goal
env (HER, ``MultiInputPolicy``) takes the goal env's Dict, which is built here from the flat
batch exactly as :class:`wmr_gym.goal.GoalPoseRegulationEnv` builds it, with the entry names
of :mod:`wmr_gym.goal` looked up in the served spec. A model that does not fit the env is
refused with a ``ValueError`` naming both shapes.
"""

from __future__ import annotations

from typing import Any, Callable

import numpy as np
from gymnasium import spaces as gspaces
from numpy.typing import NDArray

from .. import spaces
from ..goal import OBS_KEYS, ORIGIN, POSE_KEYS

Adapter = Callable[[NDArray[np.float32]], Any]


def _shape(space: Any) -> tuple[int, ...] | None:
    return None if space is None or space.shape is None else tuple(space.shape)


def adapter(name: str, model_space: Any, spec: dict[str, Any]) -> Adapter:
    """The map from the env's flat batch (K, D) to what the model of policy `name` takes."""
    served = spaces.observation_space(spec)
    if isinstance(model_space, gspaces.Dict):
        return _goal_adapter(name, model_space, spec)
    if _shape(model_space) != _shape(served):
        raise ValueError(
            f"policy {name}: the model takes observations of shape {_shape(model_space)}, "
            f"the benchmark env serves {_shape(served)} (its training config differs)"
        )
    return lambda obs: obs


def _goal_adapter(name: str, model_space: gspaces.Dict, spec: dict[str, Any]) -> Adapter:
    try:
        obs_idx = np.array([spaces.index(spec, k) for k in OBS_KEYS])
        pose_idx = np.array([spaces.index(spec, k) for k in POSE_KEYS])
    except KeyError as e:
        raise ValueError(f"policy {name}: a goal-env (Dict) model, but {e.args[0]}") from e
    built = {"observation": (len(OBS_KEYS),), "achieved_goal": (len(POSE_KEYS),), "desired_goal": ORIGIN.shape}
    taken = {k: _shape(s) for k, s in model_space.spaces.items()}
    if taken != built:
        raise ValueError(
            f"policy {name}: the model takes Dict observations of shapes {taken}, "
            f"the goal env of this server builds {built} (its training config differs)"
        )

    def adapt(obs: NDArray[np.float32]) -> dict[str, NDArray[np.float32]]:
        return {
            "observation": obs[:, obs_idx],
            "achieved_goal": obs[:, pose_idx],
            "desired_goal": np.tile(ORIGIN, (obs.shape[0], 1)),
        }

    return adapt
