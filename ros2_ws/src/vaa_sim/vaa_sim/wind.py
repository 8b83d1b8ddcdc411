"""Wind: a constant mean plus first-order Gauss-Markov gusts per NED axis.

Each gust component g follows ``dg = -g/tau dt + sigma sqrt(2/tau) dW``, the
time-domain form of the first-order (longitudinal) Dryden spectrum, with
stationary standard deviation ``sigma`` and correlation time ``tau``. It is
discretised exactly: ``g <- phi g + sigma sqrt(1 - phi^2) n`` with
``phi = exp(-dt/tau)`` and n ~ N(0, 1), so the statistics do not depend on
the step. Gusts start from a draw of the stationary distribution.
"""

from __future__ import annotations

import math

import numpy as np

from vaa_sim.noise import NormalStream
from vaa_sim.params import WindParams


class Wind:
    """Seeded wind field at the vehicle (uniform in space), NED, m/s."""

    def __init__(self, params: WindParams, rng: np.random.Generator, dt: float):
        """Prepare the gust process for a fixed step ``dt`` [s]."""
        self.params = params.validate()
        self._noise = NormalStream(rng)
        self._phi = math.exp(-dt / params.gust_time_constant)
        self._drive = [s * math.sqrt(1.0 - self._phi ** 2) for s in params.gust_std]
        n = self._noise.vec3()
        self._gust = [s * n_i for s, n_i in zip(params.gust_std, n, strict=True)]
        self._enabled = any(s > 0.0 for s in params.gust_std)
        self.mean = list(params.mean_ned)
        self.value = [m + g for m, g in zip(self.mean, self._gust, strict=True)]

    def step(self) -> list[float]:
        """Advance one step and return the wind [m/s NED]."""
        if self._enabled:
            n = self._noise.vec3()
            g = self._gust
            for i in range(3):
                g[i] = self._phi * g[i] + self._drive[i] * n[i]
            self.value = [self.mean[0] + g[0], self.mean[1] + g[1], self.mean[2] + g[2]]
        return self.value
