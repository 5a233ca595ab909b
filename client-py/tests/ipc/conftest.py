"""Fixtures of the IPC tests (helpers in ``ipc_helpers.py``)."""

from __future__ import annotations

import os
import shutil
import tempfile
from collections.abc import Iterator

import pytest

from ipc_helpers import remove_shm


@pytest.fixture
def namespace(request: pytest.FixtureRequest) -> Iterator[dict[str, str]]:
    """Environment of a private iceoryx2 namespace (root folder and prefix), removed after.

    The root is short on purpose: iceoryx2's event sockets live under it, and a Unix socket
    path has at most 107 bytes (pytest's ``tmp_path`` is too long). The prefix names the test
    module, so files one module leaves are never counted by the next."""
    tag = request.module.__name__.removeprefix("test_").replace("_", "")[:5]
    root = tempfile.mkdtemp(prefix=f"wmr{tag[0]}", dir="/tmp")
    prefix = f"wmr{tag}{os.getpid()}_"
    yield dict(os.environ, WMR_GYM_IPC_ROOT=f"{root}/iceoryx2", WMR_GYM_IPC_PREFIX=prefix)
    shutil.rmtree(root, ignore_errors=True)
    remove_shm(prefix)
