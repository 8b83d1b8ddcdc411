"""Baseline velocity loop: a cascaded PID in the style of PX4's multicopter position control.

Not the paper's controller: it exists so ``vaa bench controller`` can compare
the Lyapunov velocity controller (velocity_controller.py) with what most
users fly today, in the same harness, with the same attitude loop and mixer.
It has the same ``update`` signature and returns the same ``VelocityCommand``.

In the world frame {A} = NED, with the velocity error ``e = v_d - v``:

    a_sp = Kp e + I - Kd dv/dt + a_ff                  (derivative on the measurement)
    dI/dt = Ki e_aw                                    (anti-windup, below)
    gamma = g e3 - a_sp                                (desired body z axis times T/m)
    T_d = m_believed |gamma|                           (after the tilt limit)

No drag model, no ``Omega x V`` term, no mass estimate: the integrator alone
absorbs the mass error, the drag and the wind, as a PID does. Anti-windup:
horizontally the integrator tracks the tilt-limited acceleration
(``e_aw = e + (a_lim - a_sp)/Kp``, PX4's tracking form); vertically it stops
integrating while the thrust is saturated in the direction of the error.
Defaults are PX4's parameter defaults (MPC_XY_VEL_P_ACC 1.8, MPC_XY_VEL_I_ACC
0.4, MPC_XY_VEL_D_ACC 0.2, MPC_Z_VEL_P_ACC 4, MPC_Z_VEL_I_ACC 2,
MPC_Z_VEL_D_ACC 0), with this project's 25 deg tilt limit.
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np

from vaa_common.rotations import cross, rotation_matrix
from vaa_controller.desired_attitude import desired_quaternion
from vaa_controller.mixer import SATURATION_THRUST, SATURATION_TILT
from vaa_controller.velocity_controller import GRAVITY, VelocityCommand


@dataclasses.dataclass(frozen=True)
class PidVelocityParams:
    """Gains per NED axis [1/s, 1/s^2, -], the believed mass and the limits."""

    mass: float = 1.5                                    # [kg]
    kp: tuple[float, float, float] = (1.8, 1.8, 4.0)     # [1/s]
    ki: tuple[float, float, float] = (0.4, 0.4, 2.0)     # [1/s^2]
    kd: tuple[float, float, float] = (0.2, 0.2, 0.0)     # [-]
    derivative_cutoff: float = 5.0                       # [Hz] low-pass of dv/dt
    integrator_max: float = 5.0                          # [m/s^2]
    tilt_max: float = math.radians(35.0)                 # [rad]
    thrust_min: float = 0.5                              # [N]
    thrust_max: float = 41.0                             # [N]

    def __post_init__(self) -> None:
        """Validate: positive proportional gains, non-negative I and D, sane limits."""
        if not (self.mass > 0 and all(k > 0 for k in self.kp)
                and all(k >= 0 for k in self.ki + self.kd) and self.derivative_cutoff > 0
                and self.integrator_max > 0 and 0 < self.tilt_max < math.pi / 2
                and 0 <= self.thrust_min < self.thrust_max):
            raise ValueError(f'invalid PID velocity parameters: {self}')


class PidVelocityController:
    """The baseline; one ``update`` per control period (see the module docstring)."""

    def __init__(self, params: PidVelocityParams | None = None):
        """Start with a zero integrator."""
        self.p = params or PidVelocityParams()
        self.reset()

    def reset(self) -> None:
        """Clear the integrator and the derivative filter."""
        self.integral = np.zeros(3)
        self.delta_hat = self.integral           # reported like the paper's integrator
        self.thrust = self.p.mass * GRAVITY
        self._v_prev: np.ndarray | None = None
        self._dv = np.zeros(3)
        self._right: tuple[float, float, float] | None = None

    def update(self, dt: float, q_ned_frd, omega_frd, v_frd, v_air_frd, v_d_frd,
               dv_d_frd, yaw_d: float) -> VelocityCommand:
        """One step; inputs in the body frame as for ``VelocityController.update``."""
        p = self.p
        r = rotation_matrix(q_ned_frd)
        omega = np.asarray(omega_frd, float)
        v_d_body = np.asarray(v_d_frd, float)
        v = r @ np.asarray(v_frd, float)
        v_d = r @ v_d_body
        # FlightController passes dV_d = R^T a_ff - omega x V_d; undo it for a_ff in NED
        a_ff = r @ (np.asarray(dv_d_frd, float) + cross(omega, v_d_body))
        if self._v_prev is not None and dt > 0:
            alpha = dt / (dt + 1.0 / (2.0 * math.pi * p.derivative_cutoff))
            self._dv += alpha * ((v - self._v_prev) / dt - self._dv)
        self._v_prev = v
        err = v_d - v
        kp = np.asarray(p.kp)
        a_sp = kp * err + self.integral - np.asarray(p.kd) * self._dv + a_ff
        gamma = np.array([-a_sp[0], -a_sp[1], GRAVITY - a_sp[2]])
        flags = 0
        horizontal = math.hypot(gamma[0], gamma[1])
        a_lim = a_sp.copy()
        if gamma[2] <= 0.0 or horizontal > math.tan(p.tilt_max) * gamma[2]:
            vertical = max(gamma[2], 1e-3)
            k = math.tan(p.tilt_max) * vertical / max(horizontal, 1e-9)
            gamma = np.array([gamma[0] * k, gamma[1] * k, vertical])
            a_lim[:2] = -gamma[:2]
            flags |= SATURATION_TILT
        thrust = p.mass * float(np.linalg.norm(gamma))
        e_aw = err.copy()
        e_aw[:2] += (a_lim[:2] - a_sp[:2]) / kp[:2]
        if not p.thrust_min <= thrust <= p.thrust_max:
            flags |= SATURATION_THRUST
            high = thrust > p.thrust_max
            thrust = min(p.thrust_max, max(p.thrust_min, thrust))
            # more thrust means a more negative (upward) a_z: stop winding in that direction
            if (high and err[2] < 0) or (not high and err[2] > 0):
                e_aw[2] = 0.0
        self.thrust = thrust
        self.integral = np.clip(self.integral + dt * np.asarray(p.ki) * e_aw,
                                -p.integrator_max, p.integrator_max)
        self.delta_hat = self.integral
        gamma_unit = gamma / np.linalg.norm(gamma)
        q_d = desired_quaternion(tuple(gamma_unit), yaw_d, self._right)
        self._right = tuple(rotation_matrix(q_d)[:, 1])
        return VelocityCommand(q_d, thrust, gamma_unit, r.T @ (v - v_d),
                               r.T @ self.integral, flags)
