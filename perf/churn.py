"""Churn: connect/close cycles with kills against one long-lived server, and what they leave
(a benchmark, not a test: ``client-py/tests/ipc/test_churn.py`` runs 300 cycles in CI).

    .venv/bin/python perf/churn.py --cycles 10000

Starts a server in a private iceoryx2 namespace, counts the namespace's files in ``/dev/shm``,
runs ``client-py/tests/ipc/churn.py`` (workers that connect, reset, step and close ``make_vec(K)``
over and over, each killed at a random moment), prints its samples of the server's RSS and
files, then the files and RSS after up to 60 s of settling, against the counts before.
"""

from __future__ import annotations

import argparse
import os
import pathlib
import shutil
import subprocess
import sys
import tempfile
import time

CHURN = pathlib.Path(__file__).resolve().parents[1] / "client-py" / "tests" / "ipc" / "churn.py"


def _shm_names(prefix: str) -> set[str]:
    return {f.name for f in pathlib.Path("/dev/shm").glob(f"{prefix}*")}


def _shm(prefix: str) -> int:
    return len(_shm_names(prefix))


def _rss_kib(pid: int) -> int:
    return int(pathlib.Path(f"/proc/{pid}/status").read_text().split("VmRSS:")[1].split()[0])


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--cycles", type=int, default=10_000, help="connect/close cycles (default 10,000)")
    ap.add_argument("--parallel", type=int, default=4, help="workers at once (default 4)")
    ap.add_argument("--num-envs", type=int, default=64, help="envs per worker's vector env (default 64)")
    a = ap.parse_args()
    root = tempfile.mkdtemp(prefix="wmrb", dir="/tmp")
    prefix = f"wmrbchurn{os.getpid()}_"
    env = dict(os.environ, WMR_GYM_IPC_ROOT=f"{root}/iceoryx2", WMR_GYM_IPC_PREFIX=prefix)
    name = f"churn-{os.getpid()}"
    server = subprocess.Popen(
        [sys.executable, "-m", "wmr_gym.server", "serve", "--name", name],
        env=env,
        stdout=subprocess.PIPE,
        stderr=subprocess.DEVNULL,  # a line per reclaimed session
        text=True,
    )
    try:
        assert server.stdout is not None and server.stdout.readline().startswith("ready")
        before_names, rss0 = _shm_names(prefix), _rss_kib(server.pid)
        before = len(before_names)
        print(f"before: {before} files, server RSS {rss0} KiB", flush=True)
        cmd = [sys.executable, str(CHURN), name, str(server.pid), prefix, str(a.cycles), str(a.parallel), str(a.num_envs)]
        out = subprocess.run(cmd, env=env, capture_output=True, text=True, check=True)
        print(out.stdout, end="", flush=True)
        t0 = time.monotonic()
        while _shm(prefix) > before and time.monotonic() - t0 < 60:
            time.sleep(0.5)
        after, rss = _shm(prefix), _rss_kib(server.pid)
        print(
            f"after {time.monotonic() - t0:.1f} s of settling: {after} files ({before} before), "
            f"server RSS {rss} KiB ({rss / rss0:.3f}x the start); server alive: {server.poll() is None}"
        )
        for f in sorted(_shm_names(prefix) - before_names):
            print(f"new: {f}")
    finally:
        server.terminate()
        server.wait(30)
        shutil.rmtree(root, ignore_errors=True)
        for f in pathlib.Path("/dev/shm").glob(f"{prefix}*"):
            f.unlink(missing_ok=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())
