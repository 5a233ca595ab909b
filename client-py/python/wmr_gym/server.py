"""Run the wmr-gym simulation server inside this Python process: ``python -m wmr_gym.server``,
also installed as the ``wmr-server`` command.

The package ships the server's Rust code inside its native module, so a client that finds no
server on its name can start one with the same interpreter and no separate install step
(see :mod:`wmr_gym._launcher`). The arguments are those of ``wmr-server``, e.g.
``wmr-server serve --name NAME``; ``--help`` lists them. A server started by hand runs until
SIGINT or SIGTERM (SIGSTOP, SIGCONT and SIGTSTP do not stop it); ``serve --idle-exit-s S``
makes it exit once no client has been connected for S seconds.

Two extra options belong to this wrapper, not to the server, and must come first:

``--detach``
    Run the server in a grandchild process and return at once in the child: the server is then
    re-parented to init, so it outlives whoever started it and leaves no zombie behind. It
    prints ``pid PID`` on stdout before its ``ready`` line and ignores SIGHUP (a closing
    terminal). What the client's auto-start uses, with ``--idle-exit-s``.
``--parent-pid PID``
    Stop the server (SIGTERM to itself) when process PID is gone.
"""

from __future__ import annotations

import os
import signal
import sys
import threading
import time

from . import _core
from ._launcher import process_alive

_PARENT_POLL_S = 0.2


def _watch_parent(pid: int) -> None:
    """Sends SIGTERM to this process once the parent `pid` has exited (it is then re-parented)."""
    while os.getppid() == pid and process_alive(pid):
        time.sleep(_PARENT_POLL_S)
    os.kill(os.getpid(), signal.SIGTERM)


def _detach() -> None:
    """Forks; the parent exits at once, the child goes on as the server (see the module docs)."""
    sys.stdout.flush()
    if os.fork() > 0:
        os._exit(0)
    signal.signal(signal.SIGHUP, signal.SIG_IGN)
    print(f"pid {os.getpid()}", flush=True)


def main(argv: list[str] | None = None) -> int:
    """Entry point: strips the wrapper's options, then runs ``wmr-server`` with the rest.

    SIGINT and SIGTERM are given back their default disposition before the Rust loop starts,
    so the server's own handling (which shuts down cleanly and releases shared memory) gets
    them rather than Python's handler, which only runs between bytecodes.
    """
    args = list(sys.argv[1:] if argv is None else argv)
    parent = None
    while args and args[0] in ("--detach", "--parent-pid"):
        if args[0] == "--detach":
            _detach()
            args = args[1:]
        elif len(args) >= 2:
            parent = int(args[1])
            args = args[2:]
        else:
            break
    if parent is not None:
        threading.Thread(target=_watch_parent, args=(parent,), daemon=True).start()
    signal.signal(signal.SIGINT, signal.SIG_DFL)
    signal.signal(signal.SIGTERM, signal.SIG_DFL)
    return int(_core.run_server(["wmr-server", *args]))


if __name__ == "__main__":
    sys.exit(main())
