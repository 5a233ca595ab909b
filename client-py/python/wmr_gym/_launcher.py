"""Server lifecycle: attach to a running server, or start a shared one that outlives its starter.

A session first tries the configured name (a quick probe: a live server answers at once). If
no server answers there, this module starts
``python -m wmr_gym.server --detach serve --name NAME --idle-exit-s GRACE`` with the current
interpreter (the server's Rust code ships inside the package's native module), waits for its
``ready NAME VERSION`` line, and attaches to it like any other client.

The server started that way belongs to nobody in particular: it serves every process that
attaches to it, whoever started it, and the starter's exit (normal, Ctrl-C, kill -9) does not
stop it. It stops itself once no client has been connected for the idle grace period
(:data:`DEFAULT_GRACE_S`, or ``$WMR_GYM_SERVER_GRACE_S`` seconds), counted from its start too,
so a server whose starter died before connecting goes away as well. ``--detach`` makes it a
child of init rather than of the starter (no zombie, no ``subprocess`` object to keep), in a
process group of its own (so a terminal's Ctrl-C or Ctrl-Z reaches the client only), with
SIGHUP ignored. Its log (stderr) goes to ``<runtime dir>/<name>.log``
(:func:`runtime_dir`). A server started by hand (``wmr-server serve``) has no idle exit: it
runs until it is stopped (SIGINT or SIGTERM).
"""

from __future__ import annotations

import math
import os
import signal
import stat
import subprocess
import sys
import tempfile
import threading
import time
from typing import Any

from . import _core
from .errors import ServerError

#: Seconds to wait for a started server's ``ready`` line.
START_TIMEOUT_S = 30.0
#: Seconds the first connection attempt waits for a server to answer before one is started:
#: a running server answers at once, so this only bounds the cost of "none is running".
PROBE_TIMEOUT_S = 0.1
#: Idle grace period of an auto-started server, seconds: it exits once no client has been
#: connected for this long. ``$WMR_GYM_SERVER_GRACE_S`` overrides it.
DEFAULT_GRACE_S = 30.0
#: Environment variable with the idle grace period of auto-started servers, seconds.
GRACE_ENV = "WMR_GYM_SERVER_GRACE_S"
#: Default longest wait for one answer of the server, seconds (then ``ServerTimeout``).
#: ``$WMR_GYM_REQUEST_TIMEOUT_S`` or ``request_timeout_s=`` override it.
DEFAULT_REQUEST_TIMEOUT_S = 10.0
#: Environment variable with the default request timeout, seconds.
REQUEST_TIMEOUT_ENV = "WMR_GYM_REQUEST_TIMEOUT_S"
#: Environment variable naming the server to use when an env gets no ``server_name``.
NAME_ENV = "WMR_GYM_SERVER"
#: A server log is started afresh when it has grown past this many bytes.
_LOG_LIMIT = 1 << 20

_lock = threading.Lock()
#: Servers this process started, by name: their pid.
_spawned: dict[str, int] = {}


def default_name() -> str:
    """The server name used when none is given: ``$WMR_GYM_SERVER`` if set, else the server's
    own per-user default (``wmr-gym-u<uid>``)."""
    return os.environ.get(NAME_ENV) or str(_core.default_server_name())


def _seconds_from_env(var: str, default: float) -> float:
    text = os.environ.get(var)
    if not text:
        return default
    try:
        v = float(text)
    except ValueError:
        raise ValueError(f"${var} must be a number of seconds, got {text!r}") from None
    if not (math.isfinite(v) and 0 <= v <= 1e6):
        raise ValueError(f"${var} must be in [0, 1e6] seconds, got {text!r}")
    return v


#: Shortest idle grace period, seconds: the starter must have time to connect after the
#: server's ready line (the idle time is counted from the start too).
MIN_GRACE_S = 1.0


def grace_s() -> float:
    """The idle grace period an auto-started server gets: ``$WMR_GYM_SERVER_GRACE_S`` (at
    least :data:`MIN_GRACE_S`) or :data:`DEFAULT_GRACE_S`."""
    g = _seconds_from_env(GRACE_ENV, DEFAULT_GRACE_S)
    if g < MIN_GRACE_S:
        raise ValueError(f"${GRACE_ENV} must be at least {MIN_GRACE_S} s, got {g}")
    return g


def resolve_request_timeout(value: float | None = None) -> float:
    """The request timeout to use: `value`, else ``$WMR_GYM_REQUEST_TIMEOUT_S``, else
    :data:`DEFAULT_REQUEST_TIMEOUT_S`."""
    if value is not None:
        return float(value)
    return _seconds_from_env(REQUEST_TIMEOUT_ENV, DEFAULT_REQUEST_TIMEOUT_S) or DEFAULT_REQUEST_TIMEOUT_S


def _safe_dir(path: str) -> bool:
    """True for a folder of this user (no symbolic link) that neither group nor others may write."""
    try:
        st = os.lstat(path)
    except OSError:
        return False
    return stat.S_ISDIR(st.st_mode) and st.st_uid == os.geteuid() and not st.st_mode & 0o022


def runtime_dir() -> str | None:
    """This user's private folder for server logs (mode 0700, created if missing), the one the
    server's default iceoryx2 namespace lives in: ``$XDG_RUNTIME_DIR/wmr-gym`` when
    ``$XDG_RUNTIME_DIR`` is a safe folder (absolute, this user's, not writable by group or
    others), else ``<tmp>/wmr-gym-u<uid>``. None when it exists but is not a folder of this user
    closed to writes by others (then logs go to an anonymous file; the server refuses such a
    folder by name)."""
    base = os.environ.get("XDG_RUNTIME_DIR")
    path = (
        os.path.join(base, "wmr-gym")
        if base and os.path.isabs(base) and _safe_dir(base)
        else os.path.join(tempfile.gettempdir(), f"wmr-gym-u{os.getuid()}")
    )
    try:
        os.mkdir(path, 0o700)
    except FileExistsError:
        pass
    except OSError:
        return None
    return path if _safe_dir(path) else None


def _open_log(name: str) -> tuple[int, str | None, int]:
    """Opens (appends to) the server log of `name`; returns (fd, path, offset of this start).
    Without a usable runtime folder, or where the log file cannot be opened: an anonymous
    temporary file (path None), still readable here when the start fails."""
    d = runtime_dir()
    if d is not None:
        path = os.path.join(d, f"{name}.log")
        flags = os.O_RDWR | os.O_CREAT | os.O_APPEND | getattr(os, "O_NOFOLLOW", 0)
        try:
            fd = os.open(path, flags, 0o600)
        except OSError:
            pass
        else:
            size = os.fstat(fd).st_size
            if size > _LOG_LIMIT:
                os.ftruncate(fd, 0)
                size = 0
            return fd, path, size
    # the descriptor is duplicated while the file object is still open (closing it closes its fd)
    with tempfile.TemporaryFile() as anonymous:
        return os.dup(anonymous.fileno()), None, 0


def _log_since(fd: int, offset: int) -> str:
    try:
        return os.pread(fd, 8192, offset).decode(errors="replace").strip()
    except OSError:
        return ""


#: The server gets a process group of its own, so Ctrl-C in a terminal goes to the client only.
#: Not a session of its own: with the kernel's autogroup scheduling a new session is a separate
#: CPU group, and a client spinning on its answer then takes a core from the server's stepping
#: threads instead of yielding it (a 1024-env step took ~2x as long).
_OWN_PROCESS_GROUP: dict[str, Any] = (
    {"process_group": 0} if sys.version_info >= (3, 11) else {"preexec_fn": os.setpgrp}
)


def _start(name: str, extra_args: list[str]) -> int:
    """Starts a detached server on `name`, waits until it is ready; returns its pid.

    Raises :class:`ServerError` with the server's output when it exits first (a server already
    serving the name among them), reports another protocol version, or stays silent past
    :data:`START_TIMEOUT_S`.
    """
    cmd = [
        sys.executable,
        "-m",
        "wmr_gym.server",
        "--detach",
        "serve",
        "--name",
        name,
        "--idle-exit-s",
        repr(grace_s()),
        *extra_args,
    ]
    log_fd, log_path, offset = _open_log(name)
    try:
        return _run_until_ready(name, cmd, log_fd, log_path, offset)
    finally:
        os.close(log_fd)


def _run_until_ready(name: str, cmd: list[str], log_fd: int, log_path: str | None, offset: int) -> int:
    proc = subprocess.Popen(
        cmd,
        stdin=subprocess.DEVNULL,
        stdout=subprocess.PIPE,
        stderr=log_fd,
        **_OWN_PROCESS_GROUP,
    )
    assert proc.stdout is not None
    lines: list[str] = []
    result: dict[str, str] = {}

    def reader() -> None:
        assert proc.stdout is not None
        for raw in iter(proc.stdout.readline, b""):
            line = raw.decode(errors="replace").rstrip("\n")
            lines.append(line)
            if line.startswith(("ready ", "taken ")):
                result[line.split()[0]] = line
                return

    t = threading.Thread(target=reader, daemon=True)
    t.start()
    try:
        t.join(START_TIMEOUT_S)
    finally:
        pid = next((int(x.split()[1]) for x in lines if x.startswith("pid ")), None)
        if "ready" not in result and pid is not None:
            _kill(pid)
            t.join(5.0)  # its output ends with it
        if not t.is_alive():
            proc.stdout.close()
        # the intermediate process exits as soon as it has forked the server
        try:
            proc.wait(5.0)
        except subprocess.TimeoutExpired:
            proc.kill()
            proc.wait()
    if "taken" in result:
        # the typed answer of `serve` (exit code 3) when another server holds the name
        raise _NameTaken(f"another wmr-gym server already serves '{name}' ({result['taken']})")
    if "ready" not in result or pid is None:
        out = " | ".join(x for x in lines if not x.startswith("pid ")) or ""
        log = _log_since(log_fd, offset)
        raise ServerError(
            f"the wmr-gym server '{name}' did not start; its output: "
            f"{' | '.join(p for p in (out, log) if p) or '(none)'}"
            + (f" (log: {log_path})" if log_path else "")
        )
    parts = result["ready"].split()
    if len(parts) != 3 or parts[1] != name or parts[2] != str(_core.PROTOCOL_VERSION):
        _kill(pid)
        raise ServerError(
            f"the started server said '{result['ready']}', expected "
            f"'ready {name} {_core.PROTOCOL_VERSION}'"
        )
    return pid


class _NameTaken(ServerError):
    """The started server found its name served by another (its ``taken`` line)."""


def _kill(pid: int) -> None:
    try:
        os.kill(pid, signal.SIGKILL)
    except ProcessLookupError:
        pass


def process_alive(pid: int) -> bool:
    """True while process `pid` runs (a zombie, exited but not reaped, counts as gone)."""
    try:
        with open(f"/proc/{pid}/stat") as f:
            return f.read().rsplit(")", 1)[1].split()[0] not in ("Z", "X")
    except (FileNotFoundError, IndexError):
        return False
    except OSError:
        try:
            os.kill(pid, 0)
        except ProcessLookupError:
            return False
        except PermissionError:
            return True
        return True


def open_session(
    name: str | None,
    num_envs: int,
    config: dict[str, Any] | None,
    *,
    timeout_s: float = 1.0,
    request_timeout_s: float | None = None,
    spawn: bool = True,
    server_args: list[str] | None = None,
    reset_options: dict[str, Any] | None = None,
) -> _core.Session:
    """Opens a session of `num_envs` environments on server `name` (default: per-user name).

    Attaches to the server that answers there; with `spawn` (the default), starts a shared one
    first when none does (see the module docs). Connecting waits at most `timeout_s` (plus the
    start of a server when one is started); every later request at most `request_timeout_s`
    (:func:`resolve_request_timeout`). With ``spawn=False`` a missing server is an error after
    `timeout_s`. `reset_options` are the options of the episodes its autoresets start.
    """
    name = name or default_name()
    rt = resolve_request_timeout(request_timeout_s)
    opts = reset_options
    if not spawn:
        return _core.Session(name, num_envs, config, timeout_s, rt, opts)
    try:
        return _core.Session(name, num_envs, config, min(timeout_s, PROBE_TIMEOUT_S), rt, opts)
    except _core.ServerUnavailable:
        pass
    with _lock:  # one start per name at a time in this process
        for attempt in range(2):
            started = None
            try:
                started = _start(name, list(server_args or []))
                _spawned[name] = started
            except _NameTaken:
                # another process started a server on the name meanwhile: attach to it
                pass
            try:
                return _core.Session(name, num_envs, config, timeout_s, rt, opts)
            except _core.ServerUnavailable as e:
                # the server that held the name went away in between (its idle exit): once more
                gone = "no wmr-server is serving" in str(e) or "is gone" in str(e)
                if started is not None or attempt == 1 or not gone:
                    raise
    raise AssertionError("unreachable")


def spawned_pid(name: str | None = None) -> int | None:
    """Process id of the server this process started on `name`, while it runs (for tests and
    tools)."""
    with _lock:
        pid = _spawned.get(name or default_name())
    return pid if pid is not None and process_alive(pid) else None
