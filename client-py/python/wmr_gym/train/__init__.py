"""Training SB3 policies on the pose-regulation task (``python -m wmr_gym.train``, ``wmr-train``).

:mod:`.cli` is the command line (train, save, evaluate, benchmark beside PI and STC);
:mod:`.recipes` reads the hyperparameter files in ``recipes/`` and :mod:`.settings` merges them
with the command line; :mod:`.algos` builds the SB3 model from a recipe's keyword arguments;
:mod:`.envs` the monitored training VecEnv; :mod:`.callbacks` the progress bar, time budget,
periodic evaluation and checkpoints; :mod:`.record` the ``model.json`` beside each zip;
:mod:`.interrupt` the clean stop on Ctrl-C or SIGTERM.
"""

from __future__ import annotations

from .algos import ALGOS, make_model
from .cli import main
from .recipes import Recipe, RecipeError

__all__ = ["ALGOS", "Recipe", "RecipeError", "main", "make_model"]
