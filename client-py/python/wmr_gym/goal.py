"""The goal-conditioned variant with Dict observations, for Hindsight Experience Replay."""

from __future__ import annotations

from typing import Any, SupportsFloat

import gymnasium as gym
import numpy as np
from gymnasium import spaces as gspaces
from numpy.typing import NDArray

from . import spaces
from ._copy import RebuiltOnUnpickle
from .env import PoseRegulationEnv

#: Observation entries kept in ``observation``: the pose in the episode's goal frame, time to
#: go, the applied and the measured velocities (the reference entries depend on the goal and are
#: left out).
POSE_KEYS = ("x_goal", "y_goal", "cos_heading_error", "sin_heading_error")
OBS_KEYS = (*POSE_KEYS, "time_to_go", "v_applied", "w_applied", "v_measured", "w_measured")
#: The desired goal of every episode in its own goal frame: the origin, heading error 0.
ORIGIN = np.array([0.0, 0.0, 1.0, 0.0], dtype=np.float32)


class GoalPoseRegulationEnv(RebuiltOnUnpickle, gym.Env[dict[str, NDArray[np.float32]], NDArray[np.float32]]):
    """:class:`~wmr_gym.PoseRegulationEnv` with ``observation``, ``achieved_goal`` and
    ``desired_goal`` entries and the ``compute_reward``, ``compute_terminated`` and
    ``compute_truncated`` that HER re-evaluates.

    ## Frame
    Everything is expressed in the goal frame of the episode (origin at the goal position, x
    along the goal heading): ``achieved_goal`` is the robot pose there (x m, y m, cos and sin
    of the heading error), the episode's own ``desired_goal`` is ``(0, 0, 1, 0)``. HER may
    relabel it with any achieved pose of the episode, which is then a pose in the same frame.

    ## Rewards
    The session's reward takes its ``goal`` form (``reward={"form": "goal"}``, set by this env):
    a function of the reached pose and the goal alone, as HER needs to relabel with SB3's
    defaults. With ``p`` and ``h`` the position and heading distances between the achieved and
    the desired goal (``h = |(cos, sin)_a - (cos, sin)_d|``, about the angle between them):

    | term | value |
    |------|-------|
    | distance | ``-w_distance * (p + w_head * h)`` |
    | success | ``+w_success`` when ``p`` and the heading error are within the ``success`` tolerance |

    The server computes it; ``compute_reward`` recomputes it from the goals with the same
    ``float32`` operations, so for the episode's own goal it equals the served reward bit for
    bit (without sensor noise: with noise the server uses the true pose and the observation
    the measured one). Weights and tolerances come from the served config (``reward``,
    ``success``). ``info["is_success"]`` is the served success flag.

    ## Episode End
    As the plain env: terminated at t = tau or when the arena is left, whatever the goal, so
    ``compute_terminated`` returns the step's ``info["terminated"]``; never truncated by the env
    (``compute_truncated`` is False). Actions and arguments are those of the plain env.
    """

    metadata: dict[str, Any] = PoseRegulationEnv.metadata

    def __init__(self, render_mode: str | None = None, **kwargs: Any) -> None:
        kwargs.setdefault("include_reference", False)
        reward = dict(kwargs.get("reward") or {})
        if reward.setdefault("form", "goal") != "goal":
            raise ValueError(
                f"the goal env needs reward form 'goal' (HER recomputes rewards from goals alone), "
                f"got {reward['form']!r}"
            )
        kwargs["reward"] = reward
        self.env = PoseRegulationEnv(render_mode=render_mode, **kwargs)
        # copies and pickles rebuild from the inner env's arguments (server name resolved)
        self._init_arguments = dict(self.env._init_arguments)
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
        cfg = spec["config"]
        f32 = np.float32
        self._w_distance = f32(cfg["reward"]["distance"])
        self._w_heading = f32(cfg["reward"]["heading"])
        self._w_success = f32(cfg["reward"]["success"])
        self._tol_pos = f32(cfg["success"]["position_m"])
        self._tol_head = f32(spec["success_heading_distance"])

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
        """Steps the inner env; the reward is the served one (equal to :meth:`compute_reward`)."""
        obs, reward, terminated, truncated, info = self.env.step(action)
        info["terminated"] = bool(terminated)
        return self._dict(obs), reward, terminated, truncated, info

    def compute_reward(
        self, achieved_goal: NDArray[Any], desired_goal: NDArray[Any], info: Any
    ) -> NDArray[np.float32] | float:
        """The served reward of a step that reached `achieved_goal`, for the goal
        `desired_goal`; single goals and batches (HER). `info` is not needed."""
        a = np.asarray(achieved_goal, dtype=np.float32)
        d = np.asarray(desired_goal, dtype=np.float32)
        dx, dy = a[..., 0] - d[..., 0], a[..., 1] - d[..., 1]
        dc, ds = a[..., 2] - d[..., 2], a[..., 3] - d[..., 3]
        p, h = np.sqrt(dx * dx + dy * dy), np.sqrt(dc * dc + ds * ds)
        bonus = ((p <= self._tol_pos) & (h <= self._tol_head)).astype(np.float32)
        r = self._w_distance * -(p + self._w_heading * h) + self._w_success * bonus
        return r.astype(np.float32) if np.ndim(r) else float(r)

    def compute_terminated(self, achieved_goal: NDArray[Any], desired_goal: NDArray[Any], info: Any) -> Any:
        """Whether the step ended the episode (t = tau or the arena left): the goal does not
        change that, so it is the step's own ``info["terminated"]`` (single or a sequence)."""
        if isinstance(info, dict):
            return bool(info["terminated"])
        return np.array([bool(i["terminated"]) for i in info])

    def compute_truncated(self, achieved_goal: NDArray[Any], desired_goal: NDArray[Any], info: Any) -> Any:
        """Always False: the env never truncates (wrap it in ``TimeLimit`` for that)."""
        if isinstance(info, dict):
            return False
        return np.zeros(len(info), dtype=bool)

    def render(self) -> NDArray[np.uint8] | None:
        """Renders the inner env."""
        return self.env.render()

    def close(self) -> None:
        """Closes the inner env; idempotent."""
        self.env.close()
