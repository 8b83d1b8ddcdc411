"""Quaternion attitude control in the style of Bangura et al. 2014, with a PI on yaw rate.

Body frame FRD; quaternions (w, x, y, z) rotate FRD -> NED.

1. Attitude error in the body frame: ``q_e = q^-1 * q_d`` taken with
   ``w_e >= 0`` (the short way round). Rate setpoint
   ``omega_d = 2 K_q vec(q_e) + omega_ff`` (roll/pitch gain ``k_q``, yaw gain
   ``k_q_yaw``), each axis limited to ``rate_max``.
2. Rate loop with inertia and gyroscopic terms:
   ``tau = J (K_w (omega_d - omega) + K_i,z int(e_z) e3) + omega x J omega``:
   proportional on all axes and, as the paper says for yaw, an integral on
   the yaw-rate error (bounded, anti-windup by clamping).
For small errors ``2 vec(q_e)`` is the rotation vector from the current to
the desired attitude, so the loop is a PD on attitude per axis.
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np

from vaa_common.rotations import cross


@dataclasses.dataclass(frozen=True)
class AttitudeControlParams:
    """Gains and the vehicle inertia (as the controller believes it)."""

    inertia: tuple[float, float, float] = (0.029125, 0.029125, 0.055225)   # [kg m^2]
    k_q: float = 7.0                 # [1/s] roll/pitch attitude -> rate
    k_q_yaw: float = 3.0             # [1/s] yaw attitude -> rate
    k_rate: tuple[float, float, float] = (18.0, 18.0, 10.0)   # [1/s] rate loop
    k_i_yaw_rate: float = 5.0        # [1/s^2] yaw-rate integral
    yaw_integral_max: float = 1.0    # [rad/s] bound of the yaw-rate integral
    rate_max: tuple[float, float, float] = (4.0, 4.0, 2.0)    # [rad/s]

    def __post_init__(self) -> None:
        """Validate positive inertia and gains."""
        if not (all(j > 0 for j in self.inertia) and self.k_q > 0 and self.k_q_yaw > 0
                and all(k > 0 for k in self.k_rate) and self.k_i_yaw_rate >= 0
                and self.yaw_integral_max >= 0 and all(r > 0 for r in self.rate_max)):
            raise ValueError(f'invalid attitude-controller parameters: {self}')


def quaternion_error(q, q_d) -> np.ndarray:
    """q_e = q^-1 * q_d with w >= 0 (body-frame error rotation)."""
    w, x, y, z = q
    a = (w, -x, -y, -z)
    b = q_d
    e = np.array([a[0] * b[0] - a[1] * b[1] - a[2] * b[2] - a[3] * b[3],
                  a[0] * b[1] + a[1] * b[0] + a[2] * b[3] - a[3] * b[2],
                  a[0] * b[2] - a[1] * b[3] + a[2] * b[0] + a[3] * b[1],
                  a[0] * b[3] + a[1] * b[2] - a[2] * b[1] + a[3] * b[0]])
    return -e if e[0] < 0.0 else e


class AttitudeController:
    """Attitude -> body-rate setpoint -> torque."""

    def __init__(self, params: AttitudeControlParams | None = None):
        """Start with a zero yaw-rate integral."""
        self.p = params or AttitudeControlParams()
        self._j = np.array(self.p.inertia)
        self.yaw_integral = 0.0

    def reset(self) -> None:
        """Clear the integral (arming, mode changes)."""
        self.yaw_integral = 0.0

    def update(self, dt: float, q, omega_frd, q_d, omega_ff_frd=(0.0, 0.0, 0.0)
               ) -> tuple[np.ndarray, np.ndarray]:
        """(torque [N m], rate setpoint [rad/s]) in FRD."""
        p = self.p
        e = quaternion_error(q, q_d)
        gains = np.array([p.k_q, p.k_q, p.k_q_yaw])
        limit = np.asarray(p.rate_max)
        # np.minimum/np.maximum: np.clip's argument handling costs ~8 us per call here
        rate_d = np.minimum(np.maximum(2.0 * gains * e[1:] + np.asarray(omega_ff_frd, float),
                                       -limit), limit)
        omega = np.asarray(omega_frd, float)
        rate_err = rate_d - omega
        self.yaw_integral = min(p.yaw_integral_max, max(
            -p.yaw_integral_max, float(self.yaw_integral + dt * p.k_i_yaw_rate * rate_err[2])))
        accel = np.asarray(p.k_rate) * rate_err + np.array([0.0, 0.0, self.yaw_integral])
        torque = self._j * accel + cross(omega, self._j * omega)
        return torque, rate_d


def rotation_angle(q_a, q_b) -> float:
    """Angle [rad] of the rotation between two attitudes."""
    return 2.0 * math.acos(min(1.0, abs(float(np.dot(q_a, q_b)))))
