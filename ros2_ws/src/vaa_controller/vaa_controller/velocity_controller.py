"""The paper's Lyapunov velocity controller in the body frame (Bangura et al. 2015, Sec. 4).

Body frame {B} = FRD, world {A} = NED. Ground velocity in the body frame
``V = R^T v``; the rotor force is ``-T (e3 + K_r V_air)`` with
``K_r = diag(c, c, 0)``; unmodelled forces (a mass error, a wind gust) are
lumped into ``delta``:

    dV/dt = -W x V + g R^T e3 - (T/m)(e3 + K_r V_air) + delta            (eqs. 2-3, 13)

With the error ``~V = V - V_d`` the controller asks for the thrust
specific force (eq. 15a, drag feed-forward ``T c V``, the ``W x V_d`` term,
proportional and integral action)

    u = (T/m) e3 = g R^T e3 - dV_d/dt - W x V_d + Kp ~V + delta_hat - (T/m) K_r V_air

so that ``d~V/dt = -W x ~V - Kp ~V - (delta_hat - delta)``. Its direction is
the desired body z axis (``gamma = R u / |u|`` in NED, Remark 1) and the
thrust is its component along the current body z axis (eq. 20's e3 row):
``T_d = m u . e3``. The model error is estimated by the saturated, leaky
integrator written after eq. 20 (anti-windup):

    d delta_hat/dt = -K_delta delta_hat + K_i Sat(~V)

With ``L = |~V|^2/2 + ~delta^T K_i^-1 ~delta / 2`` and a constant delta,
``dL/dt = -~V^T Kp ~V - K_delta ...`` (negative for Kp > 0, T > 0): tested
numerically along simulated error trajectories. Limits: the tilt of
``gamma`` (default 25 deg; the horizontal part is scaled, the vertical kept),
the thrust band, and the integrator (``|delta_hat| <= delta_max``).
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np

from vaa_common.rotations import cross, rotation_matrix
from vaa_controller.desired_attitude import desired_quaternion
from vaa_controller.mixer import SATURATION_THRUST, SATURATION_TILT

GRAVITY = 9.80665  # [m/s^2]


@dataclasses.dataclass(frozen=True)
class VelocityControlParams:
    """Gains [1/s, 1/s^2] per body axis, the vehicle model and limits."""

    mass: float = 1.5                                   # [kg] as the controller believes
    drag_coefficient: float = 0.05                      # [s/m] c
    kp: tuple[float, float, float] = (4.0, 4.0, 5.0)    # [1/s]
    ki: tuple[float, float, float] = (4.0, 4.0, 6.0)    # [1/s^2]
    k_delta: float = 0.01                               # [1/s] integrator leak
    integral_input_max: float = 1.0                     # [m/s] Sat(~V) bound
    delta_max: float = 5.0                              # [m/s^2] integrator bound
    tilt_max: float = math.radians(25.0)                # [rad]
    thrust_min: float = 0.5                             # [N] collective
    thrust_max: float = 41.0                            # [N] collective

    def __post_init__(self) -> None:
        """Validate: positive gains (the Lyapunov argument needs Kp > 0), sane limits."""
        if not (self.mass > 0 and all(k > 0 for k in self.kp) and all(k >= 0 for k in self.ki)
                and self.k_delta >= 0 and 0 < self.tilt_max < math.pi / 2
                and 0 <= self.thrust_min < self.thrust_max and self.delta_max > 0
                and self.integral_input_max > 0 and self.drag_coefficient >= 0):
            raise ValueError(f'invalid velocity-controller parameters: {self}')


@dataclasses.dataclass(frozen=True)
class VelocityCommand:
    """What the attitude loop gets (vaa_msgs/AttitudeSetpoint) plus status."""

    q_d: tuple[float, float, float, float]   # FRD -> NED, w >= 0
    thrust: float                            # [N]
    gamma_ned: np.ndarray                    # desired body z axis in NED
    error_frd: np.ndarray                    # ~V [m/s]
    delta_hat: np.ndarray                    # [m/s^2]
    saturation: int                          # SATURATION_* flags


class VelocityController:
    """Eqs. 13-20 with the anti-windup integrator; one ``update`` per control period."""

    def __init__(self, params: VelocityControlParams | None = None):
        """Start with a zero integrator."""
        self.p = params or VelocityControlParams()
        self.delta_hat = np.zeros(3)
        self.thrust = self.p.mass * GRAVITY
        self._right: tuple[float, float, float] | None = None

    def reset(self) -> None:
        """Clear the integrator (mode changes, estimator resets)."""
        self.delta_hat = np.zeros(3)
        self.thrust = self.p.mass * GRAVITY

    def update(self, dt: float, q_ned_frd, omega_frd, v_frd, v_air_frd, v_d_frd,
               dv_d_frd, yaw_d: float) -> VelocityCommand:
        """One control step: estimates and desired body velocity [m/s] and its rate."""
        p = self.p
        r = rotation_matrix(q_ned_frd)
        omega = np.asarray(omega_frd, float)
        v_d = np.asarray(v_d_frd, float)
        err = np.asarray(v_frd, float) - v_d
        drag = (self.thrust / p.mass) * p.drag_coefficient * np.array(
            [v_air_frd[0], v_air_frd[1], 0.0])
        u = (GRAVITY * r[2, :] - np.asarray(dv_d_frd, float) - cross(omega, v_d)
             + np.asarray(p.kp) * err + self.delta_hat - drag)
        gamma = r @ u                                  # desired body z (times T/m), NED
        flags = 0
        horizontal = math.hypot(gamma[0], gamma[1])
        if gamma[2] <= 0.0 or horizontal > math.tan(p.tilt_max) * gamma[2]:
            # keep the vertical part (altitude), scale the horizontal to the tilt limit
            vertical = max(gamma[2], 1e-3)
            k = math.tan(p.tilt_max) * vertical / max(horizontal, 1e-9)
            gamma = np.array([gamma[0] * k, gamma[1] * k, vertical])
            flags |= SATURATION_TILT
        u_limited = r.T @ gamma
        thrust = p.mass * float(u_limited[2])          # along the current body z (eq. 20)
        if not p.thrust_min <= thrust <= p.thrust_max:
            thrust = min(p.thrust_max, max(p.thrust_min, thrust))
            flags |= SATURATION_THRUST
        self.thrust = thrust
        # np.minimum/np.maximum: np.clip's argument handling costs ~8 us per call here
        sat = np.minimum(np.maximum(err, -p.integral_input_max), p.integral_input_max)
        self.delta_hat = np.minimum(np.maximum(
            self.delta_hat + dt * (-p.k_delta * self.delta_hat + np.asarray(p.ki) * sat),
            -p.delta_max), p.delta_max)
        gamma_unit = gamma / np.linalg.norm(gamma)
        q_d = desired_quaternion(tuple(gamma_unit), yaw_d, self._right)
        self._right = tuple(rotation_matrix(q_d)[:, 1])
        return VelocityCommand(q_d, thrust, gamma_unit, err, self.delta_hat.copy(), flags)
