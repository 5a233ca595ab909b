"""Gymnasium ids of wmr-gym, registered when the package is imported.

Gymnasium 1.x no longer loads entry-point plugins, so ``import wmr_gym`` (or the module
prefix in ``gym.make("wmr_gym:WMR/PoseRegulation-v0")``) registers:

- ``WMR/PoseRegulation-v0``: random starts, goals and disturbances (the training task);
- ``WMR/PoseRegulationGoal-v0``: the same with Dict observations for HER;
- ``WMR/Paper-<case>-v0``: one of the paper's eight cases (``fig4-theta0`` ... ``fig7-p4``),
  with its start, goal, tau, 5 ms period and d = (0.1, -0.1).

Each id has a ``vector_entry_point``, so ``gym.make_vec(id, num_envs=N)`` returns the native
:class:`~wmr_gym.vector.PoseRegulationVectorEnv` (one round trip per batch).
"""

from __future__ import annotations

import gymnasium as gym

from . import _core

#: The paper's eight cases, in the order of Figs. 4 and 7 (the server's own list).
PAPER_CASES: tuple[str, ...] = tuple(_core.PAPER_CASES)

ENV_ID = "WMR/PoseRegulation-v0"
GOAL_ENV_ID = "WMR/PoseRegulationGoal-v0"


def paper_id(case: str) -> str:
    """The id of a paper case, e.g. ``WMR/Paper-fig4-theta0-v0``."""
    return f"WMR/Paper-{case}-v0"


def register_all() -> None:
    """Registers every id (skipping ids already registered, so re-imports are harmless)."""
    if ENV_ID not in gym.registry:
        gym.register(
            id=ENV_ID,
            entry_point="wmr_gym.env:PoseRegulationEnv",
            vector_entry_point="wmr_gym.vector:PoseRegulationVectorEnv",
        )
    if GOAL_ENV_ID not in gym.registry:
        gym.register(id=GOAL_ENV_ID, entry_point="wmr_gym.goal:GoalPoseRegulationEnv")
    for case in PAPER_CASES:
        if paper_id(case) not in gym.registry:
            gym.register(
                id=paper_id(case),
                entry_point="wmr_gym.env:PoseRegulationEnv",
                vector_entry_point="wmr_gym.vector:PoseRegulationVectorEnv",
                kwargs={"reset_options": {"scenario": case}},
            )
