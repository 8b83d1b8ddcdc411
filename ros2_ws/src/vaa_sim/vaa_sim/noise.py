"""Block-drawn Gaussian noise: fast, seeded and deterministic.

Drawing three normals from a numpy Generator costs about a microsecond per
call; drawing them in blocks of thousands makes sensor noise nearly free.
The sequence depends only on the Generator's seed and the order of calls.
"""

from __future__ import annotations

import numpy as np


class NormalStream:
    """Standard normal 3-vectors (or scalars) from a seeded Generator, drawn in blocks."""

    def __init__(self, rng: np.random.Generator, block: int = 4096):
        """Draw from ``rng``; ``block`` rows of 3 values at a time."""
        self._rng = rng
        self._block = block
        self._buf = rng.standard_normal((block, 3))
        self._i = 0

    def vec3(self) -> tuple[float, float, float]:
        """Next three independent N(0, 1) values."""
        if self._i >= self._block:
            self._buf = self._rng.standard_normal((self._block, 3))
            self._i = 0
        row = self._buf[self._i]
        self._i += 1
        return float(row[0]), float(row[1]), float(row[2])
