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
    """Recursive least squares of c in ``a_xy = c a_z V_xy`` with exponential forgetting."""

    def __init__(self, params: EstimatorParams):
        """Start at the configured c."""
        self.p = params
        self.c = params.drag_coefficient
        self.adapting = False
        self._sxx = 0.0       # forgotten sum of x^2, x = a_z V
        self._sxy = 0.0       # forgotten sum of x y, y = a_xy
        self.samples = 0

    def update(self, dt: float, accel_frd: Vec, v_air_frd: Vec) -> None:
        """Add one sample (bias-corrected specific force, air-relative body velocity)."""
        p = self.p
        a_z = accel_frd[2]
        speed = math.hypot(v_air_frd[0], v_air_frd[1])
        if not p.drag_adapt or -a_z < p.thrust_accel_min or speed < p.drag_min_speed:
            self.adapting = False
            return
        forget = math.exp(-dt / p.drag_adapt_time)
        x0, x1 = a_z * v_air_frd[0], a_z * v_air_frd[1]
        self._sxx = forget * self._sxx + x0 * x0 + x1 * x1
        self._sxy = forget * self._sxy + x0 * accel_frd[0] + x1 * accel_frd[1]
        self.samples += 1
        # Enough excitation: about 1 s of 0.5 m/s at hover before trusting the fit.
        if self._sxx * dt > (0.5 * 9.8) ** 2 * 0.5 * 1.0:
            self.c = min(p.drag_max, max(p.drag_min, self._sxy / self._sxx))
        self.adapting = True
