"""Shared fixtures: which backend the tests use, one default for every test.

By default (``WMR_TEST_BACKEND=server``) every test runs through a real server that the
client starts itself, as a user's code would; ``WMR_TEST_BACKEND=local`` runs the same tests
on the in-process debugging backend. The default is set here, once: test modules read
``os.environ["WMR_TEST_BACKEND"]`` or take the ``backend`` fixture.
"""

from __future__ import annotations

import json
import os
import subprocess
import sys
from typing import Any, Callable

import pytest

BACKEND = os.environ.setdefault("WMR_TEST_BACKEND", "server")

# A server name private to this test run, so the tests never attach to a server someone else
# runs under the per-user default name (nor disturb it); child processes inherit it.
os.environ["WMR_GYM_SERVER"] = f"pytest-{os.getpid()}"


@pytest.fixture
def backend() -> str:
    """The backend name passed to every env the tests make."""
    return BACKEND


@pytest.fixture(scope="session")
def offline_baseline() -> Callable[..., list[dict[str, Any]]]:
    """``wmr-server baseline --suite paper --controller both --json ARGS...`` run offline, as
    rows: the package's own server CLI (``python -m wmr_gym.server``, the Rust code of the
    installed native module), so no test builds anything. Each distinct ARGS runs once per
    test session."""
    runs: dict[tuple[str, ...], list[dict[str, Any]]] = {}

    def run(*args: str) -> list[dict[str, Any]]:
        if args not in runs:
            cmd = [sys.executable, "-m", "wmr_gym.server", "baseline", "--suite", "paper", "--controller", "both", "--json", *args]
            done = subprocess.run(cmd, capture_output=True, text=True, timeout=600, check=True)
            runs[args] = [json.loads(line) for line in done.stdout.splitlines() if line.strip()]
        return runs[args]

    return run


@pytest.fixture
def start_server() -> Callable[..., subprocess.Popen[str]]:
    """A function that starts ``python -m wmr_gym.server serve --name NAME ARGS...`` as a user
    would by hand (in the environment `env`, default this one's; `command` instead of
    ``python -m wmr_gym.server``, e.g. another user's ``wmr-server`` binary) and returns the
    process after its ``ready`` line; a server that does not get there fails the test with its
    stderr."""
    import wmr_gym

    def start(
        name: str, *args: str, env: dict[str, str] | None = None, command: list[str] | None = None
    ) -> subprocess.Popen[str]:
        proc = subprocess.Popen(
            [*(command or [sys.executable, "-m", "wmr_gym.server"]), "serve", "--name", name, *args],
            stdout=subprocess.PIPE,
            stderr=subprocess.PIPE,
            text=True,
            env=env,
        )
        assert proc.stdout is not None
        line = proc.stdout.readline()
        if line.split() != ["ready", name, str(wmr_gym.PROTOCOL_VERSION)]:
            proc.kill()
            _, err = proc.communicate(timeout=10)
            pytest.fail(f"the server '{name}' did not start: said {line!r}; {err}")
        return proc

    return start
