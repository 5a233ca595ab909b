"""Who drives an environment's step: the agent's action, or a baseline controller run by the server.

A baseline (:mod:`wmr_gym.baselines`) does not compute actions in Python: its ``predict``
returns a :class:`BaselineAction`, a NaN-filled action array that carries the
:class:`Mode` to use. Every wmr-gym env recognises it and asks the server to apply PI or STC
(with their internal state, on the reference planned at reset) instead of the action; the
command actually applied comes back in ``info["applied_action"]``.

In any other env it fails clearly instead of acting: every NumPy operation on it (``np.clip``,
arithmetic, comparisons, as envs apply to their actions) raises ``TypeError`` naming the
baseline. Code that first copies it into a plain array (``np.array(a)``, ``np.asarray(a,
dtype)``) gets NaNs, which a checking env rejects and others propagate: pass a baseline's
action to wmr-gym envs only.
"""

from __future__ import annotations

import enum
from typing import Any

import numpy as np
from numpy.typing import NDArray

from . import _core


class Mode(enum.IntEnum):
    """Step mode of one env; values are the server's wire codes (``_core.MODES``)."""

    AGENT = _core.MODES["AGENT"]
    PI = _core.MODES["PI"]
    STC = _core.MODES["STC"]


assert {m.name: m.value for m in Mode} == _core.MODES, "Mode and the server's codes differ"


class BaselineAction(np.ndarray):
    """A float32 action array of NaNs tagged with the baseline :class:`Mode` that replaces it."""

    mode: Mode

    def __new__(cls, shape: tuple[int, ...], mode: Mode) -> "BaselineAction":
        """Creates a NaN array of `shape` marked with `mode`."""
        obj = np.full(shape, np.nan, dtype=np.float32).view(cls)
        obj.mode = Mode(mode)
        return obj

    def __array_finalize__(self, obj: Any) -> None:
        """Keeps the mode on views and slices (numpy calls this on every derived array)."""
        self.mode = getattr(obj, "mode", Mode.AGENT)

    def _refuse(self, what: str) -> TypeError:
        return TypeError(
            f"a wmr-gym {self.mode.name} baseline action is not a number array (np.{what} was "
            "applied to it): it only drives wmr-gym envs, whose server runs the controller"
        )

    def __array_ufunc__(self, ufunc: Any, method: str, *inputs: Any, **kwargs: Any) -> Any:
        """Refuses every NumPy ufunc: the array stands for a controller the wmr-gym server
        runs, not for numbers another env could apply."""
        raise self._refuse(ufunc.__name__)

    def __array_function__(self, func: Any, types: Any, args: Any, kwargs: Any) -> Any:
        """Refuses every NumPy function (``np.clip`` and the like), as :meth:`__array_ufunc__`."""
        raise self._refuse(func.__name__)

    def __repr__(self) -> str:
        return f"BaselineAction(mode={self.mode.name}, shape={self.shape})"

    __str__ = __repr__


def split(actions: Any, k: int) -> tuple[Any, NDArray[np.uint8]]:
    """Returns the action batch and a (k,) uint8 mode array for it."""
    mode = actions.mode if isinstance(actions, BaselineAction) else Mode.AGENT
    if mode != Mode.AGENT:
        return np.zeros((k, 2), dtype=np.float32), np.full(k, int(mode), dtype=np.uint8)
    return actions, np.zeros(k, dtype=np.uint8)
