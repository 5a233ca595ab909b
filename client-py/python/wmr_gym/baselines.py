"""The paper's controllers as policies with Stable-Baselines3's ``predict`` signature.

``PI()`` (eq. 6) and ``STC()`` (eq. 13) can be used wherever a benchmark expects a trained SB3
model: ``action, state = policy.predict(obs)``. The controller itself runs inside the server,
with its internal state and the reference planned at reset; ``predict`` only returns a
:class:`~wmr_gym.modes.BaselineAction` telling the env to apply it. Use them with wmr-gym
envs (single, vector or SB3 VecEnv); the command applied is in ``info["applied_action"]``.
Other envs cannot use them: any NumPy operation on the action (``np.clip``, arithmetic) raises
``TypeError`` saying so (see :mod:`wmr_gym.modes`).
"""

from __future__ import annotations

from typing import Any

import numpy as np

from .modes import BaselineAction, Mode


class ServerBaseline:
    """A baseline controller run server-side, selected by its :class:`Mode`."""

    mode: Mode = Mode.PI

    def predict(
        self,
        observation: Any,
        state: Any = None,
        episode_start: Any = None,
        deterministic: bool = True,
    ) -> tuple[BaselineAction, None]:
        """Returns the tagged action for `observation` (one obs or a batch) and no RNN state.

        The controller is deterministic and keeps its state in the server, so `state`,
        `episode_start` and `deterministic` are accepted for SB3 compatibility and ignored.
        """
        obs = observation["observation"] if isinstance(observation, dict) else observation
        batch = np.shape(obs)[:-1]
        return BaselineAction((*batch, 2), self.mode), None

    def __repr__(self) -> str:
        return f"{type(self).__name__}()"


class PI(ServerBaseline):
    """The PI controller with integral action of eq. (6), on the plan made at reset."""

    mode = Mode.PI


class STC(ServerBaseline):
    """The super-twisting controller of eq. (13), on the plan made at reset."""

    mode = Mode.STC


__all__ = ["PI", "STC", "ServerBaseline"]
