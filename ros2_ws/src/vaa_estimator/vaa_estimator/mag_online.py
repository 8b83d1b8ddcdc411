"""Online magnetometer calibration against the mocap attitude, for flying on without it.

Model (FRD, tesla): ``m = R^T B + o``, with R the mocap attitude, B the
local field in the world (NED) and o the body-fixed offset (the hard iron
and the mean motor-current field that ``mag_hard_iron`` /
``mag_current_coefficients`` did not remove). Each magnetometer sample
with a fresh mocap attitude adds three linear equations in the six unknowns
``x = (B, o)``; their normal equations are forgotten with time constant
``tau`` and regularised by a weak prior (B = the first world-frame reading,
o = 0, each with ``prior_std``), then solved by Gaussian elimination once a
second.

What it can separate: o from B only along the directions in which R^T B
changes, i.e. by tilting and turning; an offset along B's direction in the
body is confounded with B's magnitude but does not turn the heading, which
is what the estimator uses it for (the yaw correction of eq. 7c after the
mocap is lost). ``ready`` once ``min_samples`` samples are in.
"""

from __future__ import annotations

import math

Vec = tuple[float, float, float]
Mat = tuple[float, ...]


class OnlineMagCalibration:
    """Recursive least squares of (B world, o body) from mocap attitudes."""

    def __init__(self, tau: float = 60.0, prior_std: float = 20e-6, min_samples: int = 500):
        """``tau`` [s] forgetting, ``prior_std`` [T] weak prior, ``min_samples`` to be ready."""
        self.tau = tau
        self.min_samples = min_samples
        self._w0 = 1.0 / (prior_std * prior_std) * 1e-12   # in the scaled unknowns below
        self._a = [0.0] * 36
        self._b = [0.0] * 6
        self._prior: list[float] | None = None
        self.samples = 0
        self.field_ned: Vec | None = None     # [T] B
        self.offset_frd: Vec = (0.0, 0.0, 0.0)  # [T] o
        self._t_solve = -math.inf

    @property
    def ready(self) -> bool:
        """A solution from enough samples exists."""
        return self.field_ned is not None and self.samples >= self.min_samples

    def update(self, t: float, dt: float, m_frd: Vec, r: Mat) -> None:
        """Add one sample: field [T, FRD], mocap attitude R (FRD -> NED, row major)."""
        # unknowns scaled to microtesla so the normal equations are well scaled
        m = (m_frd[0] * 1e6, m_frd[1] * 1e6, m_frd[2] * 1e6)
        if self._prior is None:
            b0 = (r[0] * m[0] + r[1] * m[1] + r[2] * m[2],
                  r[3] * m[0] + r[4] * m[1] + r[5] * m[2],
                  r[6] * m[0] + r[7] * m[1] + r[8] * m[2])
            self._prior = [b0[0], b0[1], b0[2], 0.0, 0.0, 0.0]
        lam = math.exp(-dt / self.tau)
        a, b = self._a, self._b
        for i in range(36):
            a[i] *= lam
        for i in range(6):
            b[i] *= lam
        for k in range(3):                   # row k: m_k = sum_j R_jk B_j + o_k
            x = (r[k], r[3 + k], r[6 + k], 1.0 if k == 0 else 0.0, 1.0 if k == 1 else 0.0,
                 1.0 if k == 2 else 0.0)
            y = m[k]
            for i in range(6):
                xi = x[i]
                if xi == 0.0:
                    continue
                b[i] += xi * y
                row = 6 * i
                for j in range(6):
                    a[row + j] += xi * x[j]
        self.samples += 1
        if t - self._t_solve >= 1.0:
            self._t_solve = t
            self._solve()

    def _solve(self) -> None:
        assert self._prior is not None
        w = self._w0
        n = 6
        aug = [[self._a[6 * i + j] + (w if i == j else 0.0) for j in range(n)]
               + [self._b[i] + w * self._prior[i]] for i in range(n)]
        for col in range(n):                 # Gaussian elimination, partial pivoting
            piv = max(range(col, n), key=lambda i: abs(aug[i][col]))
            if abs(aug[piv][col]) < 1e-12:
                return
            aug[col], aug[piv] = aug[piv], aug[col]
            for i in range(col + 1, n):
                f = aug[i][col] / aug[col][col]
                if f:
                    for j in range(col, n + 1):
                        aug[i][j] -= f * aug[col][j]
        x = [0.0] * n
        for i in range(n - 1, -1, -1):
            x[i] = (aug[i][n] - sum(aug[i][j] * x[j] for j in range(i + 1, n))) / aug[i][i]
        self.field_ned = (x[0] * 1e-6, x[1] * 1e-6, x[2] * 1e-6)
        self.offset_frd = (x[3] * 1e-6, x[4] * 1e-6, x[5] * 1e-6)
