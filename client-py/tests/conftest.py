"""Shared fixtures: which backend the env tests use.

``WMR_TEST_BACKEND=server`` (default once the server transport is in the build) runs them
through a real server started by the client; ``local`` steps the same Rust task in-process.
"""

from __future__ import annotations

import os

import pytest

BACKEND = os.environ.get("WMR_TEST_BACKEND", "local")


@pytest.fixture
def backend() -> str:
    """The backend name passed to every env the tests make."""
    return BACKEND
