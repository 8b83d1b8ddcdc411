"""Shared fixtures of the top-level tests (run inside `source scripts/env.sh`)."""

from __future__ import annotations

import os
import random
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parents[1]


@pytest.fixture
def ros_env() -> dict[str, str]:
    """Environment for a real node subprocess, on a DDS domain of its own."""
    env = dict(os.environ)
    env['ROS_DOMAIN_ID'] = str(random.SystemRandom().randint(100, 199))
    env['PYTHONUNBUFFERED'] = '1'
    return env
