"""Observation and reward normalisation of a training run (SB3's ``VecNormalize``), saved with
every model.

A recipe's ``normalize`` (the ``VecNormalize`` keyword arguments, e.g. ``{norm_obs: true,
norm_reward: true}``) wraps the training VecEnv, outside the Monitor so that the Monitor CSV
keeps the env's own returns. The running statistics are part of the model: beside every saved
``DIR/NAME.zip`` (final, best, checkpoints) they go to ``DIR/NAME.vecnormalize.pkl``
(``VecNormalize.save``), and the record ``DIR/NAME.json`` carries ``"normalize"``, the keyword
arguments. Evaluations normalise observations with the training statistics as they stand
(not updated by the evaluation); ``--resume`` continues them.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

#: ``VecNormalize`` keyword arguments a recipe's ``normalize`` may set.
KEYS = ("norm_obs", "norm_reward", "clip_obs", "clip_reward", "epsilon")


def stats_path(model_zip: Path) -> Path:
    """Where the statistics of `model_zip` are saved: ``NAME.vecnormalize.pkl`` beside it."""
    return model_zip.with_suffix(".vecnormalize.pkl")


def check(kwargs: Any, where: str) -> dict[str, Any]:
    """`kwargs` as ``VecNormalize`` keyword arguments; ``ValueError`` naming a bad key."""
    if not isinstance(kwargs, dict):
        raise ValueError(f"{where}: normalize must be a mapping of {', '.join(KEYS)}, got {type(kwargs).__name__}")
    unknown = sorted(set(kwargs) - set(KEYS))
    if unknown:
        raise ValueError(f"{where}: unknown normalize keys {', '.join(map(str, unknown))} (known: {', '.join(KEYS)})")
    return dict(kwargs)


def wrap(env: Any, kwargs: dict[str, Any], *, gamma: float) -> Any:
    """`env` in a fresh ``VecNormalize``; rewards are scaled by the return at the algorithm's
    discount `gamma`, as RL Zoo does."""
    from stable_baselines3.common.vec_env import VecNormalize

    return VecNormalize(env, gamma=gamma, **kwargs)


def resume(env: Any, model_zip: Path, kwargs: dict[str, Any]) -> Any:
    """`env` in the ``VecNormalize`` saved beside `model_zip`, training on; ``ValueError`` when
    the statistics are missing."""
    from stable_baselines3.common.vec_env import VecNormalize

    path = stats_path(model_zip)
    if not path.is_file():
        raise ValueError(
            f"--resume {model_zip}: its record says it was trained with normalize {kwargs}, "
            f"but its statistics {path.name} are not beside it"
        )
    vn = VecNormalize.load(str(path), env)
    vn.training = True
    return vn


def save(model: Any, model_zip: Path) -> None:
    """Saves the statistics of `model`'s ``VecNormalize`` beside `model_zip` (none: nothing)."""
    vn = model.get_vec_normalize_env()
    if vn is not None:
        vn.save(str(stats_path(model_zip)))


class Normalized:
    """`model` predicting on observations normalised by `vec_normalize`'s current statistics
    (SB3's ``predict`` signature; the statistics are read, never updated)."""

    def __init__(self, model: Any, vec_normalize: Any) -> None:
        self.model, self.vec_normalize = model, vec_normalize
        self.observation_space = model.observation_space
        self.action_space = model.action_space

    def predict(self, observation: Any, state: Any = None, episode_start: Any = None, deterministic: bool = True) -> tuple[Any, Any]:
        obs = self.vec_normalize.normalize_obs(observation)
        return self.model.predict(obs, state=state, episode_start=episode_start, deterministic=deterministic)


def predictor(model: Any) -> Any:
    """What evaluates `model`: the model, or with a ``VecNormalize`` training env the model on
    observations normalised by its statistics."""
    vn = model.get_vec_normalize_env()
    return model if vn is None else Normalized(model, vn)


def for_saved(model: Any, model_zip: Path) -> Any:
    """`model` (loaded from `model_zip`, whose record says it was normalised) predicting through
    its saved statistics; ``ValueError`` naming the missing file."""
    from stable_baselines3.common.vec_env import VecNormalize

    path = stats_path(model_zip)
    if not path.is_file():
        raise ValueError(f"{model_zip}: trained with VecNormalize, but its statistics {path.name} are not beside it")
    import pickle

    with path.open("rb") as f:
        vn = pickle.load(f)
    if not isinstance(vn, VecNormalize):
        raise ValueError(f"{path}: not a VecNormalize save ({type(vn).__name__})")
    vn.training = False
    return Normalized(model, vn)
