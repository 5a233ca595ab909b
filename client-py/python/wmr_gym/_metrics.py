"""Episode metrics from the rows the server answers a step with (``_core.METRIC_COLUMNS``).

A row holds the horizon metrics (``METRIC_NAMES``), then ``steps``, ``left_arena`` and the
``reference``, ``direction`` and ``trajectory`` labels as indices into
``_core.METRIC_LABELS``; NaN stands for None. :func:`as_dict` makes one episode's metrics dict
(the figures of ``wmr-server baseline --json``, value for value); :func:`batched` makes a vector env's,
one array per metric masked by ``_name`` as Gymnasium's vector infos are.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np
from numpy.typing import NDArray

from . import _core

COLUMNS: tuple[str, ...] = tuple(_core.METRIC_COLUMNS)
_LABELS: dict[str, tuple[str, ...]] = {k: tuple(v) for k, v in _core.METRIC_LABELS.items()}
_N_FLOAT = len(_core.METRIC_NAMES)
_STEPS, _LEFT = COLUMNS.index("steps"), COLUMNS.index("left_arena")
_TEXT = [(COLUMNS.index(k), k, np.array(v + (None,), dtype=object)) for k, v in _LABELS.items()]


def as_dict(row: NDArray[np.float64]) -> dict[str, Any]:
    """One episode's metrics from its row."""
    values = row.tolist()
    out: dict[str, Any] = {
        name: (None if math.isnan(v) else v) for name, v in zip(COLUMNS[:_N_FLOAT], values)
    }
    out["steps"] = int(values[_STEPS])
    out["left_arena"] = values[_LEFT] != 0.0
    for j, name, labels in _TEXT:
        v = values[j]
        out[name] = None if math.isnan(v) else labels[int(v)]
    return out


def as_dict_or_none(row: NDArray[np.float64]) -> dict[str, Any] | None:
    """:func:`as_dict`, or None for the row of an env whose episode runs (all NaN)."""
    return None if math.isnan(row[_STEPS]) else as_dict(row)


def batched(rows: NDArray[np.float64], ended: NDArray[np.bool_]) -> dict[str, Any]:
    """The metrics of the envs `ended` from their rows of `rows` (K, columns): per metric a
    (K,) array (float64; int64 steps, bool left_arena, object labels) and its mask ``_name``,
    true where the env ended and the metric is defined."""
    defined = ~np.isnan(rows) & ended[:, None]
    out: dict[str, Any] = {}
    for j, name in enumerate(COLUMNS[:_N_FLOAT]):
        out[name], out[f"_{name}"] = rows[:, j], defined[:, j]
    out["steps"] = np.where(ended, rows[:, _STEPS], 0).astype(np.int64)
    out["_steps"] = ended
    out["left_arena"] = rows[:, _LEFT] == 1.0
    out["_left_arena"] = ended
    for j, name, labels in _TEXT:
        codes = np.where(defined[:, j], rows[:, j], len(labels) - 1).astype(np.intp)
        out[name], out[f"_{name}"] = labels[codes], defined[:, j]
    return out


def of_env(metrics: dict[str, Any], index: int) -> dict[str, Any] | None:
    """Env `index`'s metrics dict from a vector env's batched ``metrics`` (what :func:`as_dict`
    gives for its row), or None when its episode did not end in that step."""
    if not metrics["_steps"][index]:
        return None
    out: dict[str, Any] = {}
    for name in COLUMNS:
        value = metrics[name][index]
        out[name] = (value.item() if hasattr(value, "item") else value) if metrics[f"_{name}"][index] else None
    return out
