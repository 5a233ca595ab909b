"""Run the wmr-gym simulation server inside this Python process: ``python -m wmr_gym.server``.

The package ships the server's Rust code inside its native module, so a client that finds no
server on its name can start one with the same interpreter and no separate install step
(see :mod:`wmr_gym._launcher`). The arguments are those of ``wmr-server``, e.g.
``python -m wmr_gym.server serve --name NAME``; ``--help`` lists them.

Two extra options belong to this wrapper, not to the server, and must come first:

``--parent-pid PID``
    Stop the server (SIGTERM to itself) when process PID is gone, so a server started for a
    client does not outlive a client that was killed before it could stop it.
"""

from __future__ import annotations

import os
import signal
import sys
import threading
import time

from . import _core

_PARENT_POLL_S = 0.2


def _pid_alive(pid: int) -> bool:
    """True while a process with this id exists (a zombie counts as gone via getppid below)."""
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except PermissionError:
        return True
    return True


def _watch_parent(pid: int) -> None:
    """Sends SIGTERM to this process once the parent `pid` has exited (it is then re-parented)."""
    while os.getppid() == pid and _pid_alive(pid):
        time.sleep(_PARENT_POLL_S)
    os.kill(os.getpid(), signal.SIGTERM)


def main(argv: list[str] | None = None) -> int:
    """Entry point: strips the wrapper's options, then runs ``wmr-server`` with the rest.

    SIGINT and SIGTERM are given back their default disposition before the Rust loop starts,
    so the server's own handling (which shuts down cleanly and releases shared memory) gets
    them rather than Python's handler, which only runs between bytecodes.
    """
    args = list(sys.argv[1:] if argv is None else argv)
    if len(args) >= 2 and args[0] == "--parent-pid":
        parent = int(args[1])
        args = args[2:]
        threading.Thread(target=_watch_parent, args=(parent,), daemon=True).start()
    signal.signal(signal.SIGINT, signal.SIG_DFL)
    signal.signal(signal.SIGTERM, signal.SIG_DFL)
    return int(_core.run_server(["wmr-server", *args]))


if __name__ == "__main__":
    sys.exit(main())
