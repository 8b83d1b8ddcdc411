"""Velocity reference model: shapes velocity setpoint steps into smooth references.

A pilot's stick, a phone or ``ros2 topic pub`` command velocity as steps. The
velocity controller (Sec. 4) has a feed-forward of the desired acceleration
(the ``-dV_d/dt`` term of eq. 15a), but a step has no usable derivative: the
whole step lands in the error, the integrator winds up during the transient
and the response overshoots. A critically damped second-order model per axis

    dv_r/dt = a_r,    da_r/dt = wn^2 (v_cmd - v_r) - 2 wn a_r

turns the step into a reference ``v_r`` whose acceleration ``a_r`` is fed
forward, so the error stays small and the integrator only learns the model
error. The reference reaches 90 % of a step after about 3.9 / wn s and its
acceleration peaks at ``wn |step| / e`` (wn = 5 rad/s: 0.78 s, 1.8 m/s^2 for
a 1 m/s step). Only velocity setpoints go through it; position setpoints
come from the trajectory generator, which is already smooth.
"""

from __future__ import annotations

import math

import numpy as np


class VelocityReference:
    """Per-axis critically damped reference (see the module docstring); NED, SI."""

    def __init__(self, natural_frequency: float = 5.0):
        """``natural_frequency`` wn [rad/s] in (0, 50]."""
        if not 0.0 < natural_frequency <= 50.0 or not math.isfinite(natural_frequency):
            raise ValueError(f'natural_frequency must be in (0, 50] rad/s, not '
                             f'{natural_frequency}')
        self.wn = natural_frequency
        self.v = np.zeros(3)
        self.a = np.zeros(3)
        self.active = False

    def reset(self, v_ned, a_ned=(0.0, 0.0, 0.0)) -> None:
        """Start from the given velocity [m/s] and acceleration [m/s^2] (no jump)."""
        self.v = np.array(v_ned, float)
        self.a = np.array(a_ned, float)
        self.active = True

    def update(self, dt: float, v_cmd_ned) -> tuple[np.ndarray, np.ndarray]:
        """Advance by ``dt`` [s] towards ``v_cmd_ned``; return (v_r, a_r).

        Integrated exactly for a constant command over ``dt`` (the model is
        linear), so the result does not depend on the step size.
        """
        wn = self.wn
        e = self.v - np.asarray(v_cmd_ned, float)      # offset from the command
        # critically damped: x(t) = (x0 + (a0 + wn x0) t) e^{-wn t}
        k = math.exp(-wn * dt)
        c = self.a + wn * e
        e_next = (e + c * dt) * k
        a_next = (c - wn * (e + c * dt)) * k
        self.v = np.asarray(v_cmd_ned, float) + e_next
        self.a = a_next
        return self.v.copy(), self.a.copy()
