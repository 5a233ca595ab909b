"""The goal-conditioned variant with Dict observations, for Hindsight Experience Replay."""

from __future__ import annotations

from typing import Any, SupportsFloat

import gymnasium as gym
import numpy as np
from gymnasium import spaces as gspaces
from numpy.typing import NDArray

from . import spaces
from .env import PoseRegulationEnv

#: Observation entries kept in ``observation``: the pose in the episode's goal frame, time to
#: go and the applied velocities (the reference entries depend on the goal and are left out).
POSE_KEYS = ("x_goal", "y_goal", "cos_heading_error", "sin_heading_error")
OBS_KEYS = (*POSE_KEYS, "time_to_go", "v_applied", "w_applied")
#: The desired goal of every episode in its own goal frame: the origin, heading error 0.
ORIGIN = np.array([0.0, 0.0, 1.0, 0.0], dtype=np.float32)


class GoalPoseRegulationEnv(gym.Env[dict[str, NDArray[np.float32]], NDArray[np.float32]]):
    """:class:`~wmr_gym.PoseRegulationEnv` with ``observation``, ``achieved_goal`` and
    ``desired_goal`` entries and a ``compute_reward`` that HER can re-evaluate.

    ## Frame
    Everything is expressed in the goal frame of the episode (origin at the goal position, x
    along the goal heading): ``achieved_goal`` is the robot pose there (x m, y m, cos and sin
    of the heading error), the episode's own ``desired_goal`` is ``(0, 0, 1, 0)``. HER may
    relabel it with any achieved pose of the episode, which is then a pose in the same frame.

    ## Rewards
    ``compute_reward`` is the pose part of the plain env's dense reward between achieved and
    desired goals: ``-(dt/tau) * (w_pos * |p_a - p_d| + w_head * (1 - cos(e_a - e_d)))``,
    weights from the served config. It has no effort or terminal term, since HER must recompute
    it from goals alone. Episode end, actions and arguments are those of the plain env.
    """

    metadata: dict[str, Any] = PoseRegulationEnv.metadata

    def __init__(self, render_mode: str | None = None, **kwargs: Any) -> None:
        kwargs.setdefault("include_reference", False)
        self.env = PoseRegulationEnv(render_mode=render_mode, **kwargs)
        self.render_mode = render_mode
        spec = self.env.task_spec
        entries = {e["name"]: e for e in spec["observation"]}
        self._obs_idx = np.array([spaces.index(spec, k) for k in OBS_KEYS])
        self._pose_idx = np.array([spaces.index(spec, k) for k in POSE_KEYS])
        pose_box = spaces.box([entries[k] for k in POSE_KEYS])
        self.observation_space = gspaces.Dict(
            {
                "observation": spaces.box([entries[k] for k in OBS_KEYS]),
                "achieved_goal": pose_box,
                "desired_goal": pose_box,
            }
        )
        self.action_space = self.env.action_space
        # the weights of the session's resolved config as the server serves it (never restated)
        reward = spec["config"]["reward"]
        self._w_pos = float(reward["position"])
        self._w_head = float(reward["heading"])
        self._dt_over_tau = float(spec["control_period"]) / float(spec["tau"])

    def _dict(self, obs: NDArray[np.float32]) -> dict[str, NDArray[np.float32]]:
        return {
            "observation": obs[self._obs_idx].astype(np.float32),
            "achieved_goal": obs[self._pose_idx].astype(np.float32),
            "desired_goal": ORIGIN.copy(),
        }

    def reset(
        self, *, seed: int | None = None, options: dict[str, Any] | None = None
    ) -> tuple[dict[str, NDArray[np.float32]], dict[str, Any]]:
        """Resets the inner env (same seeding and options)."""
        super().reset(seed=seed)
        obs, info = self.env.reset(seed=seed, options=options)
        return self._dict(obs), info

    def step(
        self, action: Any
    ) -> tuple[dict[str, NDArray[np.float32]], SupportsFloat, bool, bool, dict[str, Any]]:
        """Steps the inner env; the reward is :meth:`compute_reward` of the new pose."""
        obs, _, terminated, truncated, info = self.env.step(action)
        d = self._dict(obs)
        r = self.compute_reward(d["achieved_goal"], d["desired_goal"], info)
        return d, float(r), terminated, truncated, info

    def compute_reward(
        self, achieved_goal: NDArray[Any], desired_goal: NDArray[Any], info: Any
    ) -> NDArray[np.float32] | float:
        """Dense pose reward between goals; works on single goals and on batches (HER)."""
        a = np.asarray(achieved_goal, dtype=np.float64)
        d = np.asarray(desired_goal, dtype=np.float64)
        dist = np.linalg.norm(a[..., :2] - d[..., :2], axis=-1)
        cos_diff = a[..., 2] * d[..., 2] + a[..., 3] * d[..., 3]
        r = -self._dt_over_tau * (self._w_pos * dist + self._w_head * (1.0 - cos_diff))
        return r.astype(np.float32) if np.ndim(r) else float(r)

    def render(self) -> NDArray[np.uint8] | None:
        """Renders the inner env."""
        return self.env.render()

    def close(self) -> None:
        """Closes the inner env; idempotent."""
        self.env.close()
