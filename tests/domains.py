"""Private ROS_DOMAIN_IDs for test processes: every graph a test starts gets one of its own."""

from __future__ import annotations

import fcntl
import os
import random
import tempfile
from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path


@contextmanager
def private_domain() -> Iterator[int]:
    """A ROS_DOMAIN_ID in 100-199 that no other test on this machine holds meanwhile.

    Each id is claimed with an exclusive lock on a file in the temp directory, so
    test runs side by side (other checkouts, other users' test.sh) never share one.
    """
    ids = list(range(100, 200))
    random.SystemRandom().shuffle(ids)
    for domain in ids:
        lock = open(Path(tempfile.gettempdir()) / f'vaa-ros-domain-{domain}.lock', 'a')
        try:
            fcntl.flock(lock, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except OSError:
            lock.close()
            continue
        try:
            yield domain
        finally:
            lock.close()
        return
    raise RuntimeError('every ROS_DOMAIN_ID in 100-199 is held by a running test')


def node_env(domain: int) -> dict[str, str]:
    env = dict(os.environ)
    env['ROS_DOMAIN_ID'] = str(domain)
    env['PYTHONUNBUFFERED'] = '1'
    return env
