"""One open session of K environments on a server, shared by the single, vector and SB3 envs.

It owns the native :class:`wmr_gym._core.Session`, the parsed space spec, and the input checks
that turn bad actions into exceptions naming the problem before anything is sent. ``close()``
is idempotent and is also registered with :func:`weakref.finalize`, so a session forgotten by
its owner still closes at garbage collection or interpreter exit (a server the client started
then exits by itself after its idle grace period, see :mod:`wmr_gym._launcher`).
"""

from __future__ import annotations

import weakref
from typing import Any

import numpy as np
from numpy.typing import NDArray

from . import _core, _launcher, _metrics
from .errors import RequestError


def _close(session: _core.Session) -> None:
    """Closes the native session."""
    session.close()


class Session:
    """K environments served together; every call is one round trip for the whole batch.

    ``backend="server"`` (the default) talks to a wmr-gym server over shared memory, starting
    a shared one if none answers on `server_name` (it exits by itself once no client has been
    connected for its idle grace period). `timeout_s` bounds the connect (finding the server
    and the hello), `request_timeout_s` every later request (default 10 s, see
    :func:`wmr_gym._launcher.resolve_request_timeout`); past it, ``ServerTimeout``.
    ``backend="local"`` is an explicit opt-in that steps the same Rust task inside this
    process, without a server: a debugging aid and a way to measure what the transport costs,
    not the way the package is meant to be used. `reset_options` are the options of the
    episodes the server's autoresets start (:meth:`step_autoreset`).
    """

    def __init__(
        self,
        num_envs: int,
        config: dict[str, Any] | None = None,
        *,
        server_name: str | None = None,
        spawn_server: bool = True,
        timeout_s: float = 1.0,
        request_timeout_s: float | None = None,
        backend: str = "server",
        reset_options: dict[str, Any] | None = None,
    ) -> None:
        if not isinstance(num_envs, (int, np.integer)) or num_envs < 1:
            raise ValueError(f"num_envs must be a positive int, got {num_envs!r}")
        self.num_envs = int(num_envs)
        if backend == "server":
            self._native = _launcher.open_session(
                server_name,
                self.num_envs,
                config,
                timeout_s=timeout_s,
                request_timeout_s=request_timeout_s,
                spawn=spawn_server,
                reset_options=reset_options,
            )
        elif backend == "local":
            self._native = _core.Session.local(self.num_envs, config, reset_options)
        else:
            raise ValueError(f"backend must be 'server' or 'local', got {backend!r}")
        self._finalizer = weakref.finalize(self, _close, self._native)
        self.spec: dict[str, Any] = self._native.spec
        self.obs_dim = int(self._native.obs_dim)
        self._modes = np.zeros(self.num_envs, dtype=np.uint8)
        self._shape = (self.num_envs, 2)
        #: The one-env fast path of a session of 1 env (the single env's step): the native
        #: ``step1(action float32 (2,), mode=0) -> (obs (D,), reward float, terminated bool,
        #: truncated bool, applied (2,), success bool, metrics row or None)``, bound once. It checks the shape and finiteness
        #: itself; callers pass it float32 ndarrays only (anything else goes through
        #: :meth:`step`, which converts or refuses by name).
        self.step1 = self._native.step1

    @property
    def closed(self) -> bool:
        """True once :meth:`close` ran."""
        return not self._finalizer.alive

    @property
    def server_pid(self) -> int | None:
        """Process id of the server the session runs on (None for the local backend or once
        closed)."""
        return self._native.server_pid

    def close(self) -> None:
        """Closes the session and frees its slots on the server; safe to call more than once."""
        self._finalizer()

    def reset(
        self,
        indices: NDArray[np.uint32],
        seeds: NDArray[np.uint64],
        options: list[dict[str, Any] | None],
        with_info: bool = True,
    ) -> tuple[NDArray[np.float32], list[dict[str, Any]]]:
        """Resets the environments `indices` with `seeds` and per-env `options`.

        Returns their first observations (M, D) and, with `with_info`, the reset info of each
        (start, goal, realised disturbance, plan), from the same reply, else an empty list.
        """
        return self._native.reset(indices, seeds, options, with_info)

    def step(
        self, actions: Any, modes: NDArray[np.uint8] | None = None
    ) -> tuple[
        NDArray[np.float32],
        NDArray[np.float32],
        NDArray[np.bool_],
        NDArray[np.bool_],
        NDArray[np.float32],
        NDArray[np.bool_],
    ]:
        """Steps all K environments: (obs, reward, terminated, truncated, applied_action,
        success), success being each env's ``info["is_success"]``.

        `actions` must be a real floating array of shape (K, 2), finite where the mode is
        :attr:`Mode.AGENT` (the native module rejects NaN/infinity naming the env); `modes`
        picks, per env, the agent's action or a server-side baseline.
        """
        if (
            type(actions) is not np.ndarray
            or actions.dtype != _F32
            or actions.shape != self._shape
        ):
            actions = check_actions(actions, self.num_envs)
        return self._native.step(actions, self._modes if modes is None else modes)

    def step_autoreset(
        self, actions: Any, modes: NDArray[np.uint8], seeds: NDArray[np.uint64], mode: int
    ) -> tuple[Any, ...]:
        """:meth:`step` with the server's autoreset (`mode` 1 same-step, 2 next-step) and
        `seeds` (K,) the seed of each env's next episode: the six arrays of :meth:`step`, then
        the final observations (K, D) of the envs reset in the step (same-step; else None) and
        the metrics rows (K, ``METRIC_COLUMNS``) of the episodes that ended, one round trip."""
        if (
            type(actions) is not np.ndarray
            or actions.dtype != _F32
            or actions.shape != self._shape
        ):
            actions = check_actions(actions, self.num_envs)
        return self._native.step_autoreset(actions, modes, seeds, mode)

    def info(self, indices: NDArray[np.uint32]) -> list[dict[str, Any] | None]:
        """What the last resets of the envs `indices` drew and planned, in one round trip."""
        return self._native.info(indices)

    def metrics(self, index: int) -> dict[str, Any] | None:
        """Metrics of env `index`'s last finished episode, as ``wmr-server baseline`` reports them
        (the plan's figures None for an episode that never planned: see ``PoseRegulationEnv``),
        or None while its episode runs."""
        if not 0 <= index < self.num_envs:
            raise RequestError(f"env index {index} out of range (num_envs {self.num_envs})")
        return self.metrics_many(np.array([index], dtype=np.uint32))[0]

    def metrics_many(self, indices: NDArray[np.uint32]) -> list[dict[str, Any] | None]:
        """Metrics of the envs `indices`' last finished episodes, in one round trip."""
        return [_metrics.as_dict_or_none(row) for row in self._native.metrics(indices)]

    def state(self) -> NDArray[np.float64]:
        """True state of every env in float64, columns as ``spec["state"]`` names them."""
        return self._native.state()


_F32 = np.dtype(np.float32)


def check_actions(actions: Any, k: int) -> NDArray[np.float32]:
    """Validates a batch of actions and returns it as a float32 (K, 2) array.

    The slow path of :meth:`Session.step`, for anything but a float32 (K, 2) ndarray: raises
    :class:`RequestError` naming the problem for a non-float dtype or a wrong shape. Finiteness
    is checked by the native module, which names the env.
    """
    arr = np.asarray(actions)
    if arr.dtype.kind != "f":
        raise RequestError(
            f"action dtype must be floating point (float32 preferred), got {arr.dtype}"
        )
    if arr.shape != (k, 2):
        raise RequestError(f"action shape must be {(k, 2)}, got {arr.shape}")
    return arr.astype(np.float32, copy=False)
