"""Server lifecycle: attach to a running server, or start one for this process and stop it
when the last session that needed it closes.

A session first tries the configured name (a quick probe: a live server answers at once). If
no server answers there, this module starts
``python -m wmr_gym.server serve --name NAME`` with the current interpreter (the server's
Rust code ships inside the package's native module), waits for its ``ready NAME VERSION``
line, and counts the sessions that use it. The last :func:`release` stops it with SIGTERM
(the server then shuts down cleanly and frees its shared memory); :mod:`atexit` does the same
for servers still running when the interpreter exits. A server started by hand is attached to
and never stopped by the client.
"""

from __future__ import annotations

import atexit
import os
import subprocess
import sys
import threading
import time
from dataclasses import dataclass, field
from typing import Any

from . import _core
from .errors import ServerError

#: Seconds to wait for a started server's ``ready`` line.
START_TIMEOUT_S = 30.0
#: Seconds a stopped server gets to exit after SIGTERM before it is killed.
STOP_TIMEOUT_S = 5.0
#: Seconds the first connection attempt waits for a server to appear before one is started:
#: a running server is found at once, so this only bounds the cost of "none is running".
PROBE_TIMEOUT_S = 0.02


@dataclass
class _Spawned:
    """A server process this module started, and how many sessions use it."""

    name: str
    process: subprocess.Popen[bytes]
    users: int = 0
    log: list[str] = field(default_factory=list)
    drain: threading.Thread | None = None


_lock = threading.Lock()
_spawned: dict[str, _Spawned] = {}


#: Environment variable naming the server to use when an env gets no ``server_name``.
NAME_ENV = "WMR_GYM_SERVER"


def default_name() -> str:
    """The server name used when none is given: ``$WMR_GYM_SERVER`` if set, else the server's
    own per-user default (``wmr-gym-u<uid>``)."""
    return os.environ.get(NAME_ENV) or str(_core.default_server_name())


def _read_ready(proc: subprocess.Popen[bytes], name: str) -> list[str]:
    """Waits for the ``ready NAME VERSION`` line on the child's stdout; returns what it printed.

    Raises :class:`ServerError` with the child's output when it exits first, reports another
    protocol version, or stays silent past :data:`START_TIMEOUT_S`.
    """
    assert proc.stdout is not None
    lines: list[str] = []
    result: dict[str, str] = {}

    def reader() -> None:
        assert proc.stdout is not None
        for raw in iter(proc.stdout.readline, b""):
            line = raw.decode(errors="replace").rstrip("\n")
            lines.append(line)
            if line.startswith("ready "):
                result["ready"] = line
                return

    t = threading.Thread(target=reader, daemon=True)
    t.start()
    t.join(START_TIMEOUT_S)
    if "ready" not in result:
        proc.kill()
        proc.wait()
        raise ServerError(
            f"the wmr-gym server '{name}' did not start (exit code {proc.returncode}); "
            f"its output: {' | '.join(lines) or '(none)'}"
        )
    parts = result["ready"].split()
    if len(parts) != 3 or parts[1] != name or parts[2] != str(_core.PROTOCOL_VERSION):
        proc.kill()
        proc.wait()
        raise ServerError(
            f"the started server said '{result['ready']}', expected "
            f"'ready {name} {_core.PROTOCOL_VERSION}'"
        )
    return lines


#: The server gets a process group of its own, so Ctrl-C in a terminal goes to the client only
#: (which then stops it). Not a session of its own: with the kernel's autogroup scheduling a new
#: session is a separate CPU group, and a client spinning on its answer then takes a core from
#: the server's stepping threads instead of yielding it (a 1024-env step took ~2x as long).
_OWN_PROCESS_GROUP: dict[str, Any] = (
    {"process_group": 0} if sys.version_info >= (3, 11) else {"preexec_fn": os.setpgrp}
)


def _start(name: str, extra_args: list[str]) -> _Spawned:
    """Starts a server on `name` as a child of this process and waits until it is ready."""
    cmd = [
        sys.executable,
        "-m",
        "wmr_gym.server",
        "--parent-pid",
        str(os.getpid()),
        "serve",
        "--name",
        name,
        *extra_args,
    ]
    proc = subprocess.Popen(
        cmd,
        stdin=subprocess.DEVNULL,
        stdout=subprocess.PIPE,
        stderr=subprocess.STDOUT,
        **_OWN_PROCESS_GROUP,
    )
    log = _read_ready(proc, name)
    # Keep draining the pipe so a chatty server never blocks on a full pipe.
    drain = threading.Thread(target=_drain, args=(proc, log), daemon=True)
    drain.start()
    return _Spawned(name=name, process=proc, log=log, drain=drain)


def _drain(proc: subprocess.Popen[bytes], log: list[str]) -> None:
    """Reads the server's remaining output, keeping the last lines for error messages."""
    assert proc.stdout is not None
    for raw in iter(proc.stdout.readline, b""):
        log.append(raw.decode(errors="replace").rstrip("\n"))
        del log[:-50]


def open_session(
    name: str | None,
    num_envs: int,
    config_json: str,
    *,
    timeout_s: float = 1.0,
    spawn: bool = True,
    server_args: list[str] | None = None,
) -> tuple[_core.Session, _Spawned | None]:
    """Opens a session of `num_envs` environments on server `name` (default: per-user name).

    Returns the session and, when it runs on a server this module started, that server's
    lease to pass to :func:`release` when the session closes; ``None`` when the session is on
    a server started by someone else (attached to, never stopped). With ``spawn=False`` a
    missing server is an error after waiting `timeout_s` for one.
    """
    name = name or default_name()
    with _lock:
        own = _spawned.get(name)
        if own is not None and own.process.poll() is not None:
            del _spawned[name]  # it died (killed, crashed): forget it, a new one may start
            _close_pipe(own)
            own = None
        probe = timeout_s if (own is not None or not spawn) else min(timeout_s, PROBE_TIMEOUT_S)
        try:
            session = _core.Session(name, num_envs, config_json, probe)
        except _core.ServerUnavailable:
            if not spawn or own is not None:
                raise
            try:
                own = _start(name, list(server_args or []))
            except ServerError as e:
                if "already serving" not in str(e):
                    raise
                # another process started a server on the name meanwhile: attach to it
                return _core.Session(name, num_envs, config_json, timeout_s), None
            _spawned[name] = own
            try:
                session = _core.Session(name, num_envs, config_json, timeout_s)
            except BaseException:
                if own.users == 0:
                    _stop(own)
                    del _spawned[name]
                raise
        if own is None:
            return session, None
        own.users += 1
        return session, own


def release(lease: _Spawned | None) -> None:
    """Drops one user of the server `lease` names; the last one stops it.

    A lease of a server that died and was replaced does not count against the replacement.
    """
    if lease is None:
        return
    with _lock:
        lease.users -= 1
        if lease.users > 0:
            return
        if _spawned.get(lease.name) is lease:
            del _spawned[lease.name]
    _stop(lease)


def spawned_pid(name: str | None = None) -> int | None:
    """Process id of the server this module started on `name`, if any (for tests and tools)."""
    with _lock:
        own = _spawned.get(name or default_name())
        return None if own is None else own.process.pid


def _stop(own: _Spawned) -> None:
    """SIGTERM, then SIGKILL after :data:`STOP_TIMEOUT_S`; then closes its output pipe."""
    proc = own.process
    if proc.poll() is None:
        proc.terminate()
        try:
            proc.wait(STOP_TIMEOUT_S)
        except subprocess.TimeoutExpired:
            proc.kill()
            proc.wait()
    _close_pipe(own)


def _close_pipe(own: _Spawned) -> None:
    """Lets the drain thread read the exited server's last lines, then closes the pipe."""
    if own.drain is not None:
        own.drain.join(1.0)
    if own.process.stdout is not None:
        own.process.stdout.close()


@atexit.register
def _stop_all() -> None:
    """Stops every server this process started, at interpreter exit."""
    with _lock:
        servers = list(_spawned.values())
        _spawned.clear()
    deadline = time.monotonic() + STOP_TIMEOUT_S
    for own in servers:
        if own.process.poll() is None:
            own.process.terminate()
    for own in servers:
        try:
            own.process.wait(max(0.0, deadline - time.monotonic()))
        except subprocess.TimeoutExpired:
            own.process.kill()
            own.process.wait()
        _close_pipe(own)
