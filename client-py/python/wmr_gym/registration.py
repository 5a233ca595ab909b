"""Gymnasium ids of wmr-gym, registered when the package is imported.

Gymnasium 1.x no longer loads entry-point plugins, so ``import wmr_gym`` (or the module
prefix in ``gym.make("wmr_gym:WMR/PoseRegulation-v0")``) registers:

- ``WMR/PoseRegulation-v0``: random starts, goals and disturbances (the training task);
- ``WMR/PoseRegulationGoal-v0``: the same with Dict observations for HER;
- ``WMR/Paper-<case>-v0``: one of the paper's eight cases (``fig4-theta0`` ... ``fig7-p4``),
  with its start, goal, tau, 5 ms period and d = (0.1, -0.1) (6000 steps);
- ``WMR/PoseRegulation-<variant>-v0``: the task under one disturbance model of
  :data:`wmr_gym.variants.VARIANTS`, the table that also defines the benchmark suites, at 50 ms
  (600 steps, ``max_episode_steps`` set; see :mod:`wmr_gym.variants`).

``WMR/PoseRegulation-v0`` and the goal env have no ``max_episode_steps``: their episode length
follows whatever ``tau`` and ``control_period`` the config or a reset gives (600 steps at the
defaults), and the env terminates itself at t = tau. No id has a ``reward_threshold``: returns
scale with the start's distance and the control period, so the success rate measures solving
(see :mod:`wmr_gym.variants`).

Each id has a ``vector_entry_point``, so ``gym.make_vec(id, num_envs=N)`` returns the native
:class:`~wmr_gym.vector.PoseRegulationVectorEnv` (one round trip per batch).
"""

from __future__ import annotations

import gymnasium as gym

from . import _core
from .variants import VARIANTS

#: The paper's eight cases, in the order of Figs. 4 and 7 (the server's own list).
PAPER_CASES: tuple[str, ...] = tuple(_core.PAPER_CASES)

#: Steps of a paper case: tau = 30 s at the paper's 5 ms.
PAPER_STEPS = 6000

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
                max_episode_steps=PAPER_STEPS,
            )
    for v in VARIANTS:
        if v.env_id not in gym.registry:
            gym.register(
                id=v.env_id,
                entry_point="wmr_gym.env:PoseRegulationEnv",
                vector_entry_point="wmr_gym.vector:PoseRegulationVectorEnv",
                kwargs=v.env_config,
                max_episode_steps=v.max_episode_steps,
            )


def all_ids() -> list[str]:
    """Every id :func:`register_all` registers, in the order of the module doc."""
    return [ENV_ID, GOAL_ENV_ID, *(paper_id(c) for c in PAPER_CASES), *(v.env_id for v in VARIANTS)]
