"""The VecNormalize statistics a model was trained with, applied to what it observes.

A model trained behind SB3's ``VecNormalize`` acts on normalised observations: run on raw
ones it acts on other inputs than it learned on. Its statistics are saved beside it:

- a package model ``DIR/NAME.zip`` (``wmr-train``, ``pretrained:``) has them in
  ``DIR/NAME.vecnormalize.pkl``, and its record ``DIR/NAME.json`` then has a ``"normalize"``
  key (the VecNormalize keyword arguments);
- an RL Zoo run has them in ``ENV/vecnormalize.pkl`` of the run folder, and its
  ``ENV/config.yml`` a ``normalize`` entry (see :mod:`.zoo`).

The statistics are loaded with ``training=False`` (frozen, as RL Zoo's ``enjoy`` does); only
the observation normalisation matters for acting. A model whose record or config says it was
normalised and whose statistics file is missing is refused, naming the file: running it
anyway would give a meaningless row.
"""

from __future__ import annotations

import ast
import pickle
from pathlib import Path
from typing import Any

import numpy as np

#: Suffix of a package model's statistics file: ``NAME.zip`` -> ``NAME.vecnormalize.pkl``.
SUFFIX = ".vecnormalize.pkl"


def stats_path(model_path: Path) -> Path:
    """Where a package model's statistics are: ``DIR/NAME.vecnormalize.pkl``."""
    return model_path.with_name(model_path.stem + SUFFIX)


def normalize_kwargs(value: Any) -> dict[str, Any] | None:
    """The VecNormalize keyword arguments a record's or zoo config's ``normalize`` stands for:
    None for false or absent, ``{}`` for true (the defaults), a dict as it is, and RL Zoo's
    string form ``"dict(norm_obs=True, norm_reward=False)"`` parsed without evaluating it."""
    if value is None or value is False:
        return None
    if value is True:
        return {}
    if isinstance(value, dict):
        return dict(value)
    if isinstance(value, str):
        try:
            call = ast.parse(value, mode="eval").body
            if isinstance(call, ast.Call) and isinstance(call.func, ast.Name) and call.func.id == "dict" and not call.args:
                return {str(k.arg): ast.literal_eval(k.value) for k in call.keywords}
        except (SyntaxError, ValueError):
            pass
    raise ValueError(f"normalize = {value!r}: want true, false, a mapping or dict(key=value, ...)")


def needs_stats(value: Any) -> bool:
    """Whether a ``normalize`` entry means the model observes normalised observations."""
    kwargs = normalize_kwargs(value)
    return kwargs is not None and bool(kwargs.get("norm_obs", True))


def load(path: Path) -> Any:
    """The ``VecNormalize`` saved at `path` (by ``VecNormalize.save``), frozen."""
    from stable_baselines3.common.vec_env import VecNormalize

    try:
        with path.open("rb") as f:
            stats = pickle.load(f)
    except (OSError, pickle.UnpicklingError, EOFError, AttributeError, ImportError) as e:
        raise ValueError(f"{path}: cannot read VecNormalize statistics ({e})") from e
    if not isinstance(stats, VecNormalize):
        raise ValueError(f"{path}: not VecNormalize statistics (holds a {type(stats).__name__})")
    stats.training = False
    return stats


def for_model(name: str, path: Path | None, declared: Any, declared_in: str, model_space: Any) -> Any:
    """The frozen ``VecNormalize`` of policy `name`, or None when it has none.

    `path` is where its statistics would be; `declared` is the ``normalize`` entry of its
    record or config (`declared_in` names that file); `model_space` is the model's
    observation space. Statistics that exist are used; ``ValueError`` naming the missing file
    when `declared` says they are needed, or naming both shapes when they do not fit the model.
    """
    if path is None or not path.is_file():
        if needs_stats(declared):
            raise ValueError(
                f"policy {name}: {declared_in} says the model was trained with VecNormalize "
                f"(normalize = {declared!r}) but its statistics {path} are missing; a model run on "
                f"raw observations acts on other inputs than it learned on"
            )
        return None
    stats = load(path)
    rms = getattr(stats, "obs_rms", None)
    want = getattr(model_space, "shape", None)
    if stats.norm_obs and want is not None and hasattr(rms, "mean") and tuple(np.shape(rms.mean)) != tuple(want):
        raise ValueError(
            f"policy {name}: its VecNormalize statistics {path} are of observations of shape "
            f"{tuple(np.shape(rms.mean))}, the model takes {tuple(want)}"
        )
    return stats
