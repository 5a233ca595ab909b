"""Training recipes: hyperparameter files shipped in the package, RL Zoo style.

A recipe is ``recipes/NAME.yml`` beside this module: the algorithm, the env id, the number of
envs and steps, the task config of the training env, the SB3 keyword arguments (``hyper``,
with ``policy`` and, for HER, ``replay_buffer_class`` given by name) and the evaluation
settings, and optionally ``normalize`` (SB3's ``VecNormalize`` keyword arguments, see
:mod:`.normalize`). Tuning a recipe is editing its YAML; the command line overrides single keys
(``--hyper``, ``--config``, ``--timesteps`` ...). Errors name the problem: an unknown recipe
lists the known ones, a malformed file gives its path and the parser's message.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from ..registration import ENV_ID, GOAL_ENV_ID

#: Where the shipped recipes live (package data).
RECIPE_DIR = Path(__file__).with_name("recipes")
#: Env ids a recipe may train on.
ENV_IDS = (ENV_ID, GOAL_ENV_ID)
#: Keys of a recipe file; ``description``, ``algo`` and ``env`` are required.
KEYS = ("description", "algo", "env", "num_envs", "n_timesteps", "time_budget_min", "config", "hyper", "eval", "normalize")
#: Keys of a recipe's ``eval`` section.
EVAL_KEYS = ("suite", "every", "episodes", "benchmark_episodes", "tolerance_cm", "tolerance_deg")


class RecipeError(ValueError):
    """A recipe that does not exist or does not parse; the message names the problem."""


@dataclass
class Recipe:
    """A parsed recipe; :func:`load` fills it from ``recipes/NAME.yml``."""

    name: str
    description: str
    algo: str
    env: str = ENV_ID
    num_envs: int = 4
    n_timesteps: int = 100_000
    time_budget_min: float | None = None
    config: dict[str, Any] = field(default_factory=dict)
    hyper: dict[str, Any] = field(default_factory=dict)
    eval: dict[str, Any] = field(default_factory=dict)
    #: ``VecNormalize`` keyword arguments; None trains on the env's own observations and rewards.
    normalize: dict[str, Any] | None = None
    path: Path | None = None


def names() -> list[str]:
    """Names of the shipped recipes, sorted."""
    return sorted(p.stem for p in RECIPE_DIR.glob("*.yml"))


def path(name: str) -> Path:
    """The file of recipe `name`; :class:`RecipeError` listing the known ones otherwise."""
    p = RECIPE_DIR / f"{name}.yml"
    if not p.is_file():
        raise RecipeError(f"unknown recipe {name!r} (known: {', '.join(names())}; see --list-recipes)")
    return p


def load(name: str) -> Recipe:
    """The shipped recipe `name`."""
    return parse(path(name), name)


def parse(file: Path, name: str | None = None) -> Recipe:
    """Reads and checks a recipe file (any path, so users can keep their own)."""
    import yaml

    from .algos import ALGOS
    from .normalize import check as check_normalize

    try:
        with file.open(encoding="utf-8") as f:  # a stream, so the parser's marks name the file
            doc = yaml.safe_load(f)
    except OSError as e:
        raise RecipeError(f"recipe {file}: cannot read it ({e})") from e
    except yaml.YAMLError as e:
        raise RecipeError(f"recipe {file}: not valid YAML: {e}") from e
    if not isinstance(doc, dict):
        raise RecipeError(f"recipe {file}: want a mapping of {', '.join(KEYS)}, got {type(doc).__name__}")
    unknown = sorted(set(doc) - set(KEYS))
    if unknown:
        raise RecipeError(f"recipe {file}: unknown keys {', '.join(map(str, unknown))} (known: {', '.join(KEYS)})")
    for key in ("description", "algo", "env"):
        if key not in doc:
            raise RecipeError(f"recipe {file}: missing key {key!r}")
    if doc["algo"] not in ALGOS:
        raise RecipeError(f"recipe {file}: unknown algo {doc['algo']!r} (known: {', '.join(ALGOS)})")
    if doc["env"] not in ENV_IDS:
        raise RecipeError(f"recipe {file}: unknown env {doc['env']!r} (known: {', '.join(ENV_IDS)})")
    for key in ("config", "hyper", "eval"):
        if not isinstance(doc.get(key, {}), dict):
            raise RecipeError(f"recipe {file}: {key} must be a mapping")
    bad_eval = sorted(set(doc.get("eval", {})) - set(EVAL_KEYS))
    if bad_eval:
        raise RecipeError(f"recipe {file}: unknown eval keys {', '.join(bad_eval)} (known: {', '.join(EVAL_KEYS)})")
    if doc.get("normalize") is not None:
        try:
            doc["normalize"] = check_normalize(doc["normalize"], f"recipe {file}")
        except ValueError as e:
            raise RecipeError(str(e)) from e
    return Recipe(name=name or file.stem, path=file, **doc)


def listing() -> str:
    """One line per shipped recipe: its name and description (``--list-recipes``)."""
    rows = []
    for n in names():
        try:
            desc = load(n).description
        except RecipeError as e:
            desc = f"(broken: {e})"
        rows.append(f"{n:<14} {desc}")
    return "\n".join(rows)
