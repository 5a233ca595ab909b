"""One open session of K environments on a server, shared by the single, vector and SB3 envs.

It owns the native :class:`wmr_gym._core.Session`, the server lease from
:mod:`wmr_gym._launcher`, the parsed space spec, and the input checks that turn bad actions
into exceptions naming the problem before anything is sent. ``close()`` is idempotent and is
also registered with :func:`weakref.finalize`, so a session forgotten by its owner still
closes (and its server stops) at garbage collection or interpreter exit.
"""

from __future__ import annotations

import json
import weakref
from typing import Any

import numpy as np
from numpy.typing import NDArray

from . import _core, _launcher
from .errors import RequestError
from .modes import Mode


def _close(session: _core.Session, lease: str | None) -> None:
    """Closes the native session, then drops its server lease (in that order)."""
    try:
        session.close()
    finally:
        _launcher.release(lease)


class Session:
    """K environments served together; every call is one round trip for the whole batch.

    ``backend="server"`` (default) talks to a wmr-gym server over shared memory, starting one
    if none answers on `server_name`; ``backend="local"`` steps the same Rust task inside this
    process (no IPC: for debugging, and to measure what the transport costs).
    """

    def __init__(
        self,
        num_envs: int,
        config: dict[str, Any] | None = None,
        *,
        server_name: str | None = None,
        spawn_server: bool = True,
        timeout_s: float = 1.0,
        backend: str = "server",
    ) -> None:
        if not isinstance(num_envs, (int, np.integer)) or num_envs < 1:
            raise ValueError(f"num_envs must be a positive int, got {num_envs!r}")
        self.num_envs = int(num_envs)
        config_json = json.dumps(config or {})
        lease: str | None = None
        if backend == "server":
            self._native, lease = _launcher.open_session(
                server_name, self.num_envs, config_json, timeout_s=timeout_s, spawn=spawn_server
            )
        elif backend == "local":
            self._native = _core.Session.local(self.num_envs, config_json)
        else:
            raise ValueError(f"backend must be 'server' or 'local', got {backend!r}")
        self._finalizer = weakref.finalize(self, _close, self._native, lease)
        self.spec: dict[str, Any] = json.loads(self._native.spec_json)
        self.obs_dim = int(self._native.obs_dim)
        self._modes = np.zeros(self.num_envs, dtype=np.uint8)

    @property
    def closed(self) -> bool:
        """True once :meth:`close` ran."""
        return not self._finalizer.alive

    def close(self) -> None:
        """Closes the session and releases its server; safe to call more than once."""
        self._finalizer()

    def reset(
        self,
        indices: NDArray[np.uint32],
        seeds: NDArray[np.uint64],
        options: list[dict[str, Any] | None],
    ) -> tuple[NDArray[np.float32], list[dict[str, Any]]]:
        """Resets the environments `indices` with `seeds` and per-env `options`.

        Returns their first observations (M, D) and the reset info of each (JSON from the server).
        """
        opts = [None if o is None else json.dumps(o) for o in options]
        obs, infos = self._native.reset(indices, seeds, opts)
        return obs, [json.loads(s) for s in infos]

    def step(
        self, actions: Any, modes: NDArray[np.uint8] | None = None
    ) -> tuple[
        NDArray[np.float32],
        NDArray[np.float32],
        NDArray[np.bool_],
        NDArray[np.bool_],
        NDArray[np.float32],
    ]:
        """Steps all K environments: (obs, reward, terminated, truncated, applied_action).

        `actions` must be a real floating array of shape (K, 2), finite where the mode is
        :attr:`Mode.AGENT`; `modes` picks, per env, the agent's action or a server-side baseline.
        """
        modes = self._modes if modes is None else modes
        a = check_actions(actions, self.num_envs, modes)
        return self._native.step(a, modes)

    def metrics(self, index: int) -> dict[str, float] | None:
        """Metrics of env `index`'s last finished episode, as ``wmr-server baseline`` reports them."""
        s = self._native.metrics(index)
        return None if s is None else json.loads(s)

    def state(self) -> NDArray[np.float64]:
        """True state of every env in float64, columns as ``spec["state"]`` names them."""
        return self._native.state()


def check_actions(actions: Any, k: int, modes: NDArray[np.uint8]) -> NDArray[np.float32]:
    """Validates a batch of actions and returns it as a contiguous float32 (K, 2) array.

    Raises :class:`RequestError` naming the problem for a non-float dtype, a wrong shape, or a
    NaN/infinite entry in an env driven by the agent (baseline envs ignore their action).
    """
    arr = np.asarray(actions)
    if not (np.issubdtype(arr.dtype, np.floating)):
        raise RequestError(
            f"action dtype must be floating point (float32 preferred), got {arr.dtype}"
        )
    if arr.shape != (k, 2):
        raise RequestError(f"action shape must be {(k, 2)}, got {arr.shape}")
    agent = modes == Mode.AGENT
    if not np.isfinite(arr[agent]).all():
        bad = [int(i) for i in np.flatnonzero(agent & ~np.isfinite(arr).all(axis=1))]
        raise RequestError(f"action must be finite (NaN or infinity in env {bad})")
    return np.ascontiguousarray(arr, dtype=np.float32)
