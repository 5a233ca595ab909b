"""Ctrl-C and SIGTERM during training stop it cleanly instead of killing it with a traceback.

The handler only records the signal; a callback ends ``model.learn`` at the next env step
(between SB3's updates, never inside one), so the model and its record are saved whole and
the command exits with the shell's code for the signal (130 for SIGINT, 143 for SIGTERM). A
second signal while stopping raises ``KeyboardInterrupt`` as usual, for an impatient user.
"""

from __future__ import annotations

import signal
from types import FrameType
from typing import Any

from stable_baselines3.common.callbacks import BaseCallback

SIGNALS = (signal.SIGINT, signal.SIGTERM)


class StopOnSignal(BaseCallback):
    """A callback that stops training once SIGINT or SIGTERM arrived; a context manager that
    installs the handlers for its ``with`` block and restores the previous ones after."""

    def __init__(self) -> None:
        super().__init__()
        self.signum: int | None = None
        self._previous: dict[int, Any] = {}

    def __enter__(self) -> "StopOnSignal":
        for s in SIGNALS:
            self._previous[s] = signal.signal(s, self._handle)
        return self

    def __exit__(self, *exc: Any) -> None:
        for s, handler in self._previous.items():
            signal.signal(s, handler)
        self._previous.clear()

    def _handle(self, signum: int, frame: FrameType | None) -> None:
        if self.signum is not None:
            raise KeyboardInterrupt
        self.signum = signum

    @property
    def stopped(self) -> bool:
        """Whether a signal ended training."""
        return self.signum is not None

    @property
    def exit_code(self) -> int:
        """128 + the signal number, as a shell reports a process the signal ended."""
        return 128 + int(self.signum or 0)

    @property
    def name(self) -> str:
        """``SIGINT`` or ``SIGTERM``."""
        return signal.Signals(self.signum).name if self.signum else ""

    def _on_step(self) -> bool:
        return self.signum is None
