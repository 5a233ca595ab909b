"""The training record ``NAME.json`` beside every saved ``NAME.zip``, and where a replay buffer
is saved beside a model.

The record says what the model is: the recipe, algorithm, env id, the task config the server
resolved (every key, ``control_period`` included, so the benchmark runs the model at its own
period and reward), the SB3 keyword arguments, the seed, steps and wall time, and every
evaluation, and ``normalize`` (the ``VecNormalize`` keyword arguments, or None: see
:mod:`.normalize`; the statistics are ``NAME.vecnormalize.pkl`` beside). A resumed run's record continues the one it resumed from: steps and wall time add
up, evaluations are appended.
"""

from __future__ import annotations

import json
import re
from pathlib import Path
from typing import Any

from .. import __version__
from ..models import meta_path

#: SB3's CheckpointCallback names: ``<prefix>_<N>_steps.zip`` and
#: ``<prefix>_replay_buffer_<N>_steps.pkl``.
_CHECKPOINT = re.compile(r"^(?P<prefix>.+)_(?P<steps>\d+)_steps$")


def write(model_zip: Path, record: dict[str, Any]) -> Path:
    """Writes `record` beside `model_zip`; returns its path."""
    p = meta_path(model_zip)
    p.write_text(json.dumps(record, indent=1, default=str) + "\n", encoding="utf-8")
    return p


def read(model_zip: Path) -> dict[str, Any] | None:
    """The record beside `model_zip`, or None when there is none."""
    p = meta_path(model_zip)
    return json.loads(p.read_text(encoding="utf-8")) if p.is_file() else None


def replay_buffer_path(model_zip: Path) -> Path:
    """Where the replay buffer of `model_zip` is saved: ``NAME_replay_buffer.pkl``, or for a
    checkpoint ``<prefix>_<N>_steps.zip`` SB3's ``<prefix>_replay_buffer_<N>_steps.pkl``."""
    stem = model_zip.with_suffix("").name
    m = _CHECKPOINT.match(stem)
    name = f"{m['prefix']}_replay_buffer_{m['steps']}_steps.pkl" if m else f"{stem}_replay_buffer.pkl"
    return model_zip.with_name(name)


def make(
    *,
    recipe: str,
    algo: str,
    env_id: str,
    timesteps: int,
    wall_time_s: float,
    seed: int,
    num_envs: int,
    config: dict[str, Any],
    hyper: dict[str, Any],
    evaluations: list[dict[str, Any]],
    previous: dict[str, Any] | None = None,
    resumed_from: str | None = None,
    interrupted: str | None = None,
    normalize: dict[str, Any] | None = None,
) -> dict[str, Any]:
    """The record of a run; with `previous` (the record resumed from) the wall time and the
    evaluations continue it."""
    prior_wall = float(previous.get("wall_time_s", 0.0)) if previous else 0.0
    rec: dict[str, Any] = {
        "recipe": recipe,
        "algo": algo,
        "env": env_id,
        "timesteps": int(timesteps),
        "wall_time_s": round(prior_wall + wall_time_s, 1),
        "seed": seed,
        "num_envs": num_envs,
        "config": config,
        "hyper": hyper,
        "normalize": normalize,
        "evaluations": [*(previous or {}).get("evaluations", []), *evaluations],
        "wmr_gym": __version__,
    }
    runs = [*(previous or {}).get("runs", [])]
    runs.append({"timesteps": int(timesteps), "wall_time_s": round(wall_time_s, 1), "resumed_from": resumed_from, "interrupted": interrupted})
    rec["runs"] = runs
    return rec
