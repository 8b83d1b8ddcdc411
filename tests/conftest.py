"""Shared fixtures of the top-level tests (run inside `source scripts/env.sh`)."""

from __future__ import annotations

from collections.abc import Iterator
from pathlib import Path

import pytest
from domains import node_env, private_domain

REPO = Path(__file__).resolve().parents[1]


@pytest.fixture
def ros_env() -> Iterator[dict[str, str]]:
    """Environment for a real node subprocess, on a DDS domain of its own."""
    with private_domain() as domain:
        yield node_env(domain)


@pytest.fixture(scope='module')
def module_ros_env() -> Iterator[dict[str, str]]:
    """Like ``ros_env``, one domain for a whole module (a graph shared by its tests)."""
    with private_domain() as domain:
        yield node_env(domain)
