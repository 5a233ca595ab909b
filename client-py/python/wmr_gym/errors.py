"""Exceptions raised by wmr-gym, all subclasses of :class:`WmrError`.

They are defined in the native module (so Rust code raises them directly) and re-exported here:

- :class:`RequestError` (also a ``ValueError``): the request was rejected and names the problem
  (a NaN action, a wrong shape or dtype, an unknown reset option or scenario); the session is
  still usable.
- :class:`ServerUnavailable` (also a ``ConnectionError``): no server answers on the name.
- :class:`ServerDied` (also a ``ConnectionError``): the server died or shut down; the session
  is closed, a new environment starts a new server.
- :class:`ServerTimeout` (a :class:`ServerDied`, also a ``TimeoutError``): the server is alive
  but did not answer within the request timeout (stopped with SIGSTOP or Ctrl-Z, or
  overloaded); the message names it and its pid; the session is closed.
- :class:`ServerError`: a server this package started failed to come up.
"""

from __future__ import annotations

from ._core import RequestError, ServerDied, ServerTimeout, ServerUnavailable, WmrError


class ServerError(WmrError):
    """A server started by the client did not come up, or reported another protocol version."""


__all__ = [
    "WmrError",
    "RequestError",
    "ServerUnavailable",
    "ServerDied",
    "ServerTimeout",
    "ServerError",
]
