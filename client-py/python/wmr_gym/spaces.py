"""Gymnasium spaces built from the spec the server serves, so Python never restates a bound."""

from __future__ import annotations

from typing import Any

import numpy as np
from gymnasium import spaces


def box(entries: list[dict[str, Any]]) -> spaces.Box:
    """A float32 Box whose bounds are the spec entries' ``low``/``high``, in entry order."""
    low = np.array([e["low"] for e in entries], dtype=np.float32)
    high = np.array([e["high"] for e in entries], dtype=np.float32)
    return spaces.Box(low=low, high=high, dtype=np.float32)


def observation_space(spec: dict[str, Any]) -> spaces.Box:
    """The observation Box of a session's spec."""
    return box(spec["observation"])


def action_space(spec: dict[str, Any]) -> spaces.Box:
    """The action Box of a session's spec (the normalised ``[-1, 1]^2`` of the task)."""
    return box(spec["action"])


def names(entries: list[dict[str, Any]]) -> list[str]:
    """Entry names in order (column labels for tables and plots)."""
    return [str(e["name"]) for e in entries]


def index(spec: dict[str, Any], name: str) -> int:
    """Position of the observation entry `name`; KeyError naming the known entries otherwise."""
    n = names(spec["observation"])
    if name not in n:
        raise KeyError(f"observation has no entry '{name}' (entries: {', '.join(n)})")
    return n.index(name)
