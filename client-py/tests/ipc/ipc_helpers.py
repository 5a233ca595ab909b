"""Helpers of the IPC tests: a namespace's files, and the other user of the two-user tests."""

from __future__ import annotations

import pathlib

#: Where iceoryx2 keeps its shared-memory files, each named with the namespace's prefix.
SHM = pathlib.Path("/dev/shm")
#: The user that plays another user on this machine (through ``runuser``, as root).
OTHER = "nobody"


def shm_files(prefix: str) -> list[pathlib.Path]:
    """The shared-memory files of the namespace with `prefix`."""
    return sorted(SHM.glob(f"{prefix}*"))


def remove_shm(prefix: str) -> None:
    """Removes the shared-memory files of the namespace with `prefix`."""
    for f in shm_files(prefix):
        f.unlink(missing_ok=True)


def node_folders(env: dict[str, str]) -> int:
    """How many iceoryx2 node folders the namespace of `env` holds (one per live node)."""
    nodes = pathlib.Path(env["WMR_GYM_IPC_ROOT"]) / "nodes"
    return sum(1 for p in nodes.iterdir() if p.is_dir()) if nodes.is_dir() else 0


def other_uid() -> int | None:
    """The uid of :data:`OTHER`, or None where there is no such user."""
    try:
        import pwd

        return pwd.getpwnam(OTHER).pw_uid
    except (ImportError, KeyError):
        return None
