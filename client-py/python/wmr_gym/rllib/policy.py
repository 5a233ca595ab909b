"""An RLlib policy (its RLModule) as a benchmark policy: SB3's ``predict``, saved and loaded.

:func:`save_policy` writes the trained RLModule of an algorithm and a record of the task config
it trained in (``wmr-gym.json``: the env config, hence the control period); :func:`load_policy`
reads both back. ``wmr-benchmark --policy rllib:DIR`` runs such a policy beside PI and STC in
the config of its record, like a Stable-Baselines3 model with its ``model.json``
(:mod:`wmr_gym.benchmark.policies`).
"""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

import numpy as np
import torch
from numpy.typing import NDArray

#: The record written beside the RLModule: algorithm, env config, Ray version.
RECORD = "wmr-gym.json"
#: The folder of the RLModule checkpoint inside a saved policy.
MODULE_DIR = "module"


class ModulePolicy:
    """An RLlib RLModule (torch) with SB3's ``predict(obs) -> (actions, None)``.

    Deterministic: the mean of the module's action distribution (its
    ``to_deterministic()``), clipped to the action box [-1, 1] (the box RLlib's action
    normalization maps onto, so the module's output is the env's action unchanged);
    otherwise a sample of it. `observation_space` is the module's.
    """

    def __init__(self, module: Any) -> None:
        self.module = module
        self.observation_space = module.observation_space
        self._dist = module.get_inference_action_dist_cls()

    def predict(
        self,
        observation: Any,
        state: Any = None,
        episode_start: Any = None,
        deterministic: bool = True,
    ) -> tuple[NDArray[np.float32], None]:
        """Actions (K, 2) for a batch of observations (K, D), or (2,) for one."""
        obs = np.asarray(observation, dtype=np.float32)
        single = obs.ndim == 1
        with torch.no_grad():
            out = self.module.forward_inference({"obs": torch.from_numpy(obs[None] if single else obs)})
            dist = self._dist.from_logits(out["action_dist_inputs"])
            action = (dist.to_deterministic() if deterministic else dist).sample().cpu().numpy()
        action = np.clip(action, -1.0, 1.0).astype(np.float32)
        return (action[0] if single else action), None


def save_policy(algo: Any, path: str | Path, env_config: dict[str, Any]) -> Path:
    """Saves `algo`'s trained RLModule under `path` with the record of the `env_config` it
    trained in; returns `path`."""
    import ray

    path = Path(path)
    path.mkdir(parents=True, exist_ok=True)
    algo.get_module().save_to_path(str((path / MODULE_DIR).resolve()))
    record = {"algorithm": type(algo).__name__, "config": dict(env_config), "ray": ray.__version__}
    (path / RECORD).write_text(json.dumps(record, indent=2) + "\n")
    return path


def load_policy(path: str | Path) -> tuple[ModulePolicy, dict[str, Any]]:
    """The policy saved by :func:`save_policy` under `path`, and its record. ``ValueError``
    naming the path when it holds no such policy."""
    from ray.rllib.core.rl_module.rl_module import RLModule

    path = Path(path)
    if not (path / RECORD).is_file() or not (path / MODULE_DIR).is_dir():
        raise ValueError(
            f"{path}: not a policy saved by wmr_gym.rllib.save_policy (needs {RECORD} and "
            f"{MODULE_DIR}/ there)"
        )
    module = RLModule.from_checkpoint(str((path / MODULE_DIR).resolve()))
    return ModulePolicy(module), json.loads((path / RECORD).read_text())
