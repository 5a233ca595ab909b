"""Shared fixtures: which backend the tests use, one default for every test.

By default (``WMR_TEST_BACKEND=server``) every test runs through a real server that the
client starts itself, as a user's code would; ``WMR_TEST_BACKEND=local`` runs the same tests
on the in-process debugging backend. The default is set here, once: test modules read
``os.environ["WMR_TEST_BACKEND"]`` or take the ``backend`` fixture.
"""

from __future__ import annotations

import os

import pytest

BACKEND = os.environ.setdefault("WMR_TEST_BACKEND", "server")

# A server name private to this test run, so the tests never attach to a server someone else
# runs under the per-user default name (nor disturb it); child processes inherit it.
os.environ["WMR_GYM_SERVER"] = f"pytest-{os.getpid()}"


@pytest.fixture
def backend() -> str:
    """The backend name passed to every env the tests make."""
    return BACKEND
