"""The rotor-drag model as a body-velocity sensor, and an online estimate of c.

Paper eq. 4: with D = -T K_r V, K_r = diag(c, c, 0), the specific force is
``a = (D - T e3)/m``, so ``a_z = -T/m`` and ``a_x = c a_z V_x``,
``a_y = c a_z V_y``: the accelerometer measures the air-relative body
velocity ``V_xy = a_xy / (c a_z)``. In flight a_z is about -g (FRD), so
forward motion reads a negative a_x. The inversion is meaningless when the
thrust is near zero (on the ground, in free fall): ``body_velocity_from_drag``
returns None unless ``-a_z`` exceeds a threshold.

Beyond the paper (which calibrates c offline, Fig. 6): while an inertial
velocity is available, ``DragEstimator`` fits ``a_xy = c (a_z V_xy)`` by
exponentially forgotten least squares (a scalar recursive least squares
with time constant ``drag_adapt_time``), using the air-relative velocity
from the mocap/GPS velocity and the wind estimate; it adapts only while the
thrust is high and the air speed is informative, is bounded, and freezes
when aiding is lost so Filter 1 keeps the last good value.
"""

from __future__ import annotations

import math

from vaa_estimator.params import EstimatorParams

Vec = tuple[float, float, float]


def body_velocity_from_drag(accel_frd: Vec, c: float, thrust_accel_min: float
                            ) -> tuple[float, float] | None:
    """(V_x, V_y) [m/s] from bias-corrected specific force [m/s^2, FRD] (eq. 4), or None."""
    a_z = accel_frd[2]
    if -a_z < thrust_accel_min or c <= 0.0:
        return None
    k = 1.0 / (c * a_z)
    return accel_frd[0] * k, accel_frd[1] * k


class DragEstimator:
    """Least squares of c and the wind in ``a_xy = c a_z [R^T (v - W)]_xy``, forgetting.

    Unknowns ``theta = (c, c W_n, c W_e)`` (W_z = 0): each IMU sample gives
    two linear equations, ``a_x = c a_z (R^T v)_x - a_z (R^T)_{x,n} (c W_n)
    - a_z (R^T)_{x,e} (c W_e)`` and the same for y, with the ground velocity v
    from mocap/GPS. Fitting the wind jointly keeps c observable: fitted
    against the filter's own wind estimate instead, any c is self-consistent
    (a wrong c makes a matching wrong wind). Normal equations with
    exponential forgetting (time constant ``drag_adapt_time``), solved by
    Cramer's rule every 20 samples once they are well conditioned.
    """

    def __init__(self, params: EstimatorParams):
        """Start at the configured c."""
        self.p = params
        self.c = params.drag_coefficient
        self.adapting = False
        self._a = [0.0] * 9          # 3x3 normal matrix, row major
        self._b = [0.0] * 3
        self.samples = 0

    def update(self, dt: float, accel_frd: Vec, v_ned: Vec, r: tuple[float, ...]) -> None:
        """Add one sample: bias-corrected specific force (FRD), ground velocity (NED), R."""
        p = self.p
        a_z = accel_frd[2]
        if not p.drag_adapt or -a_z < p.thrust_accel_min:
            self.adapting = False
            return
        # body-frame ground velocity and the world->body rows used
        vb_x = r[0] * v_ned[0] + r[3] * v_ned[1] + r[6] * v_ned[2]
        vb_y = r[1] * v_ned[0] + r[4] * v_ned[1] + r[7] * v_ned[2]
        rows = ((a_z * vb_x, -a_z * r[0], -a_z * r[3], accel_frd[0]),
                (a_z * vb_y, -a_z * r[1], -a_z * r[4], accel_frd[1]))
        lam = math.exp(-dt / p.drag_adapt_time)
        a, b = self._a, self._b
        for i in range(9):
            a[i] *= lam
        for i in range(3):
            b[i] *= lam
        for x0, x1, x2, y in rows:
            x = (x0, x1, x2)
            for i in range(3):
                b[i] += x[i] * y
                for j in range(3):
                    a[3 * i + j] += x[i] * x[j]
        self.samples += 1
        self.adapting = True
        if self.samples >= p.drag_adapt_min_samples and self.samples % 20 == 0:
            self._solve()

    def _solve(self) -> None:
        a, b = self._a, self._b
        det = (a[0] * (a[4] * a[8] - a[5] * a[7]) - a[1] * (a[3] * a[8] - a[5] * a[6])
               + a[2] * (a[3] * a[7] - a[4] * a[6]))
        scale = a[0] * a[4] * a[8]
        if scale <= 0.0 or det < 1e-6 * scale:       # not enough excitation yet
            return
        det_c = (b[0] * (a[4] * a[8] - a[5] * a[7]) - a[1] * (b[1] * a[8] - a[5] * b[2])
                 + a[2] * (b[1] * a[7] - a[4] * b[2]))
        c0, k = self.p.drag_coefficient, self.p.drag_adapt_range
        self.c = min(c0 * k, max(c0 / k, det_c / det))
