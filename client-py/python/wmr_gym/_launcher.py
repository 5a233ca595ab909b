"""Server lifecycle: attach to a running server, or start one for this process and stop it
when the last session that needed it closes.

A session first tries the configured name. If no server answers there, this module starts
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

from . import _core
from .errors import ServerError

#: Seconds to wait for a started server's ``ready`` line.
START_TIMEOUT_S = 30.0
#: Seconds a stopped server gets to exit after SIGTERM before it is killed.
STOP_TIMEOUT_S = 5.0


@dataclass
class _Spawned:
    """A server process this module started, and how many sessions use it."""

    name: str
    process: subprocess.Popen[bytes]
    users: int = 0
    log: list[str] = field(default_factory=list)


_lock = threading.Lock()
_spawned: dict[str, _Spawned] = {}


def default_name() -> str:
    """The server name used when none is given: the server's own per-user default."""
    return str(_core.default_server_name())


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
        start_new_session=True,  # Ctrl-C in a terminal goes to the client, which then stops it
    )
    log = _read_ready(proc, name)
    # Keep draining the pipe so a chatty server never blocks on a full pipe.
    threading.Thread(target=_drain, args=(proc, log), daemon=True).start()
    return _Spawned(name=name, process=proc, log=log)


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
) -> tuple[_core.Session, str | None]:
    """Opens a session of `num_envs` environments on server `name` (default: per-user name).

    Returns the session and, when this module started (or reuses a server it started) for it,
    the name to pass to :func:`release` when the session closes; ``None`` when the session is
    on a server started by someone else. With ``spawn=False`` a missing server is an error.
    """
    name = name or default_name()
    with _lock:
        own = _spawned.get(name)
        if own is not None and own.process.poll() is not None:
            del _spawned[name]  # it died (killed, crashed): forget it, a new one may start
            own = None
        try:
            session = _core.Session(name, num_envs, config_json, timeout_s)
        except _core.ServerUnavailable:
            if not spawn or own is not None:
                raise
            own = _start(name, list(server_args or []))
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
        return session, name


def release(name: str | None) -> None:
    """Drops one user of a server this module started; the last one stops it."""
    if name is None:
        return
    with _lock:
        own = _spawned.get(name)
        if own is None:
            return
        own.users -= 1
        if own.users <= 0:
            del _spawned[name]
            _stop(own)


def spawned_pid(name: str | None = None) -> int | None:
    """Process id of the server this module started on `name`, if any (for tests and tools)."""
    with _lock:
        own = _spawned.get(name or default_name())
        return None if own is None else own.process.pid


def _stop(own: _Spawned) -> None:
    """SIGTERM, then SIGKILL after :data:`STOP_TIMEOUT_S`."""
    proc = own.process
    if proc.poll() is None:
        proc.terminate()
        try:
            proc.wait(STOP_TIMEOUT_S)
        except subprocess.TimeoutExpired:
            proc.kill()
            proc.wait()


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
