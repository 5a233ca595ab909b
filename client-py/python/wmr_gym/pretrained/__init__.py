"""Pretrained SB3 models shipped in the package: ``wmr-benchmark --policy pretrained:NAME``.

Each model is ``NAME.zip`` (saved by SB3) with its training record ``NAME.json`` beside it (the
record ``wmr-train`` writes: recipe, steps, wall time, seed, the task config it was trained in),
so the benchmark runs it at its own control period and config, and, for a model trained behind
VecNormalize, its statistics ``NAME.vecnormalize.pkl`` (see
:mod:`wmr_gym.benchmark.normalization`). ``README.md`` in this directory lists what is shipped
and how each was produced.
"""

from __future__ import annotations

import builtins
import json
from pathlib import Path
from typing import Any

#: The directory the models are shipped in (package data).
DIRECTORY = Path(__file__).parent


def list() -> builtins.list[str]:
    """Names of the shipped models, sorted (empty until models are shipped)."""
    return sorted(p.stem for p in DIRECTORY.glob("*.zip"))


def path(name: str) -> Path:
    """The zip of model `name`; ``ValueError`` listing the shipped ones otherwise."""
    p = DIRECTORY / f"{name}.zip"
    if not name or "/" in name or not p.is_file():
        known = ", ".join(list()) or "none shipped yet"
        raise ValueError(f"no pretrained model {name!r} (known: {known}; see {DIRECTORY / 'README.md'})")
    return p


def record(name: str) -> dict[str, Any]:
    """The training record of model `name` ({} when its ``NAME.json`` is missing)."""
    p = path(name).with_suffix(".json")
    return json.loads(p.read_text(encoding="utf-8")) if p.is_file() else {}


def load(name: str) -> Any:
    """The SB3 model `name` on the CPU (its algorithm read from the zip), without its
    VecNormalize statistics: ``wmr_gym.benchmark.resolve("pretrained:NAME")`` applies them."""
    from ..models import detect_algorithm, load_model

    p = path(name)
    return load_model(detect_algorithm(p), p)
