"""Fixtures of the Ray RLlib tests (helpers in ``rllib_helpers.py``).

They need the client's ``rllib`` extra (``.venv-rllib``, made by ``scripts/venv-rllib.sh``);
``scripts/test.sh`` runs them with ``.venv-rllib/bin/python -m pytest client-py/tests/rllib``.
Ray workers inherit this process's environment: the per-run server name of
``tests/conftest.py`` and the iceoryx2 namespace of the test run.
"""

from __future__ import annotations

import os
from typing import Iterator

import pytest

pytest.importorskip("ray.rllib", reason="needs the rllib extra: scripts/venv-rllib.sh")

import ray  # noqa: E402

os.environ.setdefault("RAY_USAGE_STATS_ENABLED", "0")


@pytest.fixture
def local_ray() -> Iterator[None]:
    """A local Ray of 2 CPUs for one test."""
    ray.init(num_cpus=2, include_dashboard=False, log_to_driver=False)
    try:
        yield
    finally:
        ray.shutdown()
