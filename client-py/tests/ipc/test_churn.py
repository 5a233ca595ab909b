"""Clients that connect, reset, step and close over and over, and are killed at random moments
of it, leave nothing behind in a running server: within 60 s the namespace's files in
``/dev/shm`` are back to their count before the churn, no node folder but the server's is left,
and the server's resident memory does not grow with the cycles.

The shared-memory files once grew by ~20 per 300 cycles, for as long as the server lived: a
request of a client killed before the server answered it stayed borrowed in the server
(iceoryx2 0.10 dropped it without releasing it; ``server/vendor/README.md``), and with it the
connection's file. CI runs ``CYCLES`` (300) cycles; ``$WMR_CHURN_CYCLES`` sets another count
(``perf/churn.py`` runs 10,000). Runs in a namespace of its own."""

from __future__ import annotations

import os
import pathlib
import subprocess
import sys
import time
from collections.abc import Callable

import pytest
from ipc_helpers import node_folders, shm_files

CYCLES = int(os.environ.get("WMR_CHURN_CYCLES", "300"))
CHURN = pathlib.Path(__file__).with_name("churn.py")


def test_connect_close_churn_with_kills_leaves_no_files_and_no_memory_behind(
    namespace: dict[str, str], start_server: Callable[..., subprocess.Popen[str]]
) -> None:
    name = f"pytest-churn-{os.getpid()}"
    prefix = namespace["WMR_GYM_IPC_PREFIX"]
    server = start_server(name, env=namespace)
    try:
        before_names = {f.name for f in shm_files(prefix)}
        before = len(before_names)
        out = subprocess.run(
            [sys.executable, str(CHURN), name, str(server.pid), prefix, str(CYCLES), "4", "64"],
            env=namespace,
            capture_output=True,
            text=True,
            timeout=max(600, CYCLES),
        )
        assert out.returncode == 0, out.stderr[-2000:]
        print(out.stdout)
        lines = out.stdout.splitlines()
        stats = dict(kv.split("=") for kv in lines[0].split())
        assert int(stats["cycles"]) >= CYCLES and int(stats["kills"]) >= CYCLES // 10, lines[0]
        assert server.poll() is None, "the server died in the churn"
        samples = [dict(kv.split("=") for kv in line.split()[1:]) for line in lines[1:]]
        assert max(int(s["shm"]) for s in samples) > before, "no client was caught holding files: no churn"

        deadline = time.monotonic() + 60
        while (len(shm_files(prefix)) > before or node_folders(namespace) > 1) and time.monotonic() < deadline:
            time.sleep(0.5)
        left = [f.name for f in shm_files(prefix)]
        new = sorted(set(left) - before_names)
        assert len(left) <= before, f"{len(left)} files in /dev/shm 60 s after the churn, {before} before; new: {new}"
        assert node_folders(namespace) <= 1, f"{node_folders(namespace)} node folders left"
        # the resident set after the churn against the one after the first tenth of it (warm)
        rss = int(pathlib.Path(f"/proc/{server.pid}/status").read_text().split("VmRSS:")[1].split()[0])
        warm = int(samples[1]["rss_kib"]) if len(samples) > 1 else rss
        assert rss <= warm * 1.25 + 4096, f"server RSS {rss} KiB after the churn, {warm} KiB early in it"
    finally:
        server.terminate()
        _, err = server.communicate(timeout=30)
    assert server.returncode == 0, err[-3000:]
    assert "panic" not in err, err[-3000:]
