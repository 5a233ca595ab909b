"""Training SB3 policies on the pose-regulation task (``python -m wmr_gym.train``).

:mod:`.cli` is the command line (train, save, evaluate, benchmark beside PI and STC),
:mod:`.algos` builds the SB3 algorithm with this task's defaults, :mod:`.callbacks` holds the
progress bar and the periodic evaluation on a fixed benchmark suite.
"""

from __future__ import annotations

from .algos import ALGOS, make_model
from .cli import main

__all__ = ["ALGOS", "main", "make_model"]
