"""A Stable-Baselines3 ``VecEnv`` over one server session (one round trip per batch).

SB3 conventions: ``reset()`` returns only observations, ``step_wait()`` returns
``(obs, rewards, dones, infos)`` with one info dict per env; an env whose episode ended is
reset at once, its last observation in ``infos[i]["terminal_observation"]`` and
``infos[i]["TimeLimit.truncated"]`` true when it was truncated rather than terminated (SB3
bootstraps the value there). Seeds passed with ``seed()`` apply at the next ``reset()``.
"""

from __future__ import annotations

from typing import Any, Sequence

import numpy as np
from gymnasium.vector import AutoresetMode
from numpy.typing import NDArray
from stable_baselines3.common.vec_env.base_vec_env import VecEnv, VecEnvIndices

from . import _metrics, modes
from ._copy import RebuiltOnUnpickle
from .vector import PoseRegulationVectorEnv


class SB3VecEnv(RebuiltOnUnpickle, VecEnv):
    """SB3's vectorised-env API on :class:`~wmr_gym.vector.PoseRegulationVectorEnv`.

    Arguments are those of the vector env (``num_envs``, ``server_name``, ``render_mode``, task
    config ...). With ``render_mode="rgb_array"``, ``render()`` and ``get_images()`` give env
    0's image (drawing every env would cost a figure per env per step), which is what
    ``VecVideoRecorder`` records. Copies and pickles rebuild it from its arguments.
    """

    def __init__(self, num_envs: int = 1, **kwargs: Any) -> None:
        if kwargs.get("autoreset_mode", AutoresetMode.SAME_STEP) not in (AutoresetMode.SAME_STEP, "SameStep"):
            raise ValueError("SB3's VecEnv resets an env in the step that ends it: autoreset_mode must be SAME_STEP")
        self.venv = PoseRegulationVectorEnv(num_envs, **kwargs)
        self._init_arguments = dict(self.venv._init_arguments)
        super().__init__(
            self.venv.num_envs, self.venv.single_observation_space, self.venv.single_action_space
        )
        self.metadata = {**self.metadata, "render_fps": self.venv.metadata["render_fps"]}
        self._actions: Any = None
        self._seed: int | None = None
        self._reset_options: dict[str, Any] | None = None

    def reset(self) -> NDArray[np.float32]:
        """Resets every env; uses the seed and options set since the last reset."""
        obs, _ = self.venv.reset(seed=self._seed, options=self._reset_options)
        self._seed = None
        self._reset_options = None
        self.reset_infos = [{} for _ in range(self.num_envs)]
        return obs

    def set_options(self, options: list[dict[str, Any]] | dict[str, Any] | None = None) -> None:
        """Options for the next reset (one dict for all envs; per-env lists are not supported)."""
        if isinstance(options, list):
            if any(o != options[0] for o in options):
                raise ValueError("per-env reset options are not supported; pass one dict")
            options = options[0] if options else None
        self._reset_options = options

    def seed(self, seed: int | None = None) -> Sequence[None | int]:
        """Seeds the next reset: env i gets seed + i."""
        self._seed = seed
        return [None if seed is None else seed + i for i in range(self.num_envs)]

    def step_async(self, actions: NDArray[Any]) -> None:
        """Stores the actions (or a baseline's tagged action) for :meth:`step_wait`."""
        self._actions = actions

    def step_wait(self) -> tuple[NDArray[np.float32], NDArray[np.float32], NDArray[np.bool_], list[dict[str, Any]]]:
        """Steps all envs in one round trip; finished envs are reset within the call."""
        actions = self._actions
        if not isinstance(actions, modes.BaselineAction):
            actions = np.asarray(actions)
        obs, rew, term, trunc, applied, success, final_obs, rows = self.venv.advance(actions)
        dones = term | trunc
        # SB3 wants one dict per env; iterating the rows is the cheapest way to build them
        infos: list[dict[str, Any]] = [
            {"applied_action": a, "is_success": s} for a, s in zip(applied, success.tolist())
        ]
        for i in np.flatnonzero(dones):
            infos[i]["terminal_observation"] = final_obs[i]
            infos[i]["TimeLimit.truncated"] = bool(trunc[i] and not term[i])
            infos[i]["metrics"] = _metrics.as_dict(rows[i])
        return obs, rew, dones, infos  # float32 from the task, as SB3 wants

    def close(self) -> None:
        """Closes the session."""
        self.venv.close()

    def get_attr(self, attr_name: str, indices: VecEnvIndices = None) -> list[Any]:
        """Attributes of the (shared) vector env, once per selected index."""
        value = getattr(self.venv, attr_name)
        return [value for _ in self._get_indices(indices)]

    def set_attr(self, attr_name: str, value: Any, indices: VecEnvIndices = None) -> None:
        """Sets an attribute on the vector env (shared by all indices)."""
        setattr(self.venv, attr_name, value)

    def env_method(
        self, method_name: str, *method_args: Any, indices: VecEnvIndices = None, **method_kwargs: Any
    ) -> list[Any]:
        """Calls a method of the vector env once per selected index."""
        fn = getattr(self.venv, method_name)
        return [fn(*method_args, **method_kwargs) for _ in self._get_indices(indices)]

    def env_is_wrapped(self, wrapper_class: type, indices: VecEnvIndices = None) -> list[bool]:
        """The envs are native, never wrapped by gymnasium wrappers."""
        return [False for _ in self._get_indices(indices)]

    def get_images(self) -> Sequence[NDArray[Any] | None]:
        """Env 0's image, as the only one (see the class docstring); none without a render mode."""
        if self.render_mode != "rgb_array":
            return [None for _ in range(self.num_envs)]
        return [self.venv.render()]
