"""Copying and pickling an env as the arguments that built it.

Why: an env is a session on a server (or an in-process one); the session itself cannot be
copied. What identifies the env is its constructor's arguments (the task config, the reset
options) and the server it runs on, so a pickle holds exactly those, with the server name
resolved (``server_name=None`` means the per-user default of the pickling process), and
unpickling builds the env again: a new session on that server, started there if none answers
and `spawn_server` allows. The copy starts unreset, as a new env does (call ``reset()``);
episode state is not carried over. If the server cannot be reached the unpickling raises the
connect error, with a note saying which env was being restored and where.
"""

from __future__ import annotations

from typing import Any

from . import _launcher

#: Key of the constructor arguments in a pickled env's state.
_KEY = "wmr_gym_init"


def init_arguments(backend: str, server_name: str | None, **kwargs: Any) -> dict[str, Any]:
    """The arguments to rebuild an env with: `kwargs` plus the backend and, on a server, its
    resolved name."""
    if backend == "server" and server_name is None:
        server_name = _launcher.default_name()
    return {"backend": backend, "server_name": server_name, **kwargs}


class RebuiltOnUnpickle:
    """Pickling (``pickle``, ``cloudpickle``) and ``copy.copy``/``copy.deepcopy`` as the
    constructor's arguments, stored by the subclass in ``self._init_arguments``."""

    _init_arguments: dict[str, Any]

    def __getstate__(self) -> dict[str, Any]:
        return {_KEY: dict(self._init_arguments)}

    def __setstate__(self, state: dict[str, Any]) -> None:
        args = dict(state[_KEY])
        try:
            self.__init__(**args)  # type: ignore[misc]
        except Exception as e:
            where = "in this process" if args.get("backend") == "local" else f"on server {args.get('server_name')!r}"
            e.add_note(f"while rebuilding an unpickled {type(self).__name__} {where} (a pickled env is its "
                       "constructor's arguments; unpickling opens a new session)")
            raise
