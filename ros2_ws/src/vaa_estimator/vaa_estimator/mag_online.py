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
        # The normal equations have a fixed structure, since the rows of one sample are
        # x_k = (R_0k, R_1k, R_2k, e_k) and R is orthonormal: sum_k x_k x_k^T =
        # [[I, R], [R^T, I]]; so only n, the sum of R and the right-hand side are kept.
        self._n = 0.0
        self._sum_r = [0.0] * 9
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
        m0, m1, m2 = m_frd[0] * 1e6, m_frd[1] * 1e6, m_frd[2] * 1e6
        rm = (r[0] * m0 + r[1] * m1 + r[2] * m2, r[3] * m0 + r[4] * m1 + r[5] * m2,
              r[6] * m0 + r[7] * m1 + r[8] * m2)                     # R m: the B rows
        if self._prior is None:
            self._prior = [rm[0], rm[1], rm[2], 0.0, 0.0, 0.0]
        lam = math.exp(-dt / self.tau)
        self._n = lam * self._n + 1.0
        sr = self._sum_r
        for i in range(9):
            sr[i] = lam * sr[i] + r[i]
        b = self._b
        b[0] = lam * b[0] + rm[0]
        b[1] = lam * b[1] + rm[1]
        b[2] = lam * b[2] + rm[2]
        b[3] = lam * b[3] + m0
        b[4] = lam * b[4] + m1
        b[5] = lam * b[5] + m2
        self.samples += 1
        if t - self._t_solve >= 1.0:
            self._t_solve = t
            self._solve()

    def _solve(self) -> None:
        assert self._prior is not None
        w, n, sr = self._w0, self._n, self._sum_r
        a = [[0.0] * 6 for _ in range(6)]
        for i in range(3):
            a[i][i] = a[3 + i][3 + i] = n
            for j in range(3):
                a[i][3 + j] = sr[3 * i + j]          # sum of R_ij: B_i meets o_j
                a[3 + j][i] = sr[3 * i + j]
        size = 6
        aug = [[a[i][j] + (w if i == j else 0.0) for j in range(size)]
               + [self._b[i] + w * self._prior[i]] for i in range(size)]
        for col in range(size):              # Gaussian elimination, partial pivoting
            piv = max(range(col, size), key=lambda i: abs(aug[i][col]))
            if abs(aug[piv][col]) < 1e-12:
                return
            aug[col], aug[piv] = aug[piv], aug[col]
            for i in range(col + 1, size):
                f = aug[i][col] / aug[col][col]
                if f:
                    for j in range(col, size + 1):
                        aug[i][j] -= f * aug[col][j]
        x = [0.0] * size
        for i in range(size - 1, -1, -1):
            x[i] = (aug[i][size] - sum(aug[i][j] * x[j] for j in range(i + 1, size))) / aug[i][i]
        self.field_ned = (x[0] * 1e-6, x[1] * 1e-6, x[2] * 1e-6)
        self.offset_frd = (x[3] * 1e-6, x[4] * 1e-6, x[5] * 1e-6)
