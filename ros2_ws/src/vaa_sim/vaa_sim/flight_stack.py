"""The interface through which batch runs fly the vehicle, and a truth-fed stand-in.

``FlightStack`` is what ``vaa sim`` calls at every physics step with the
sensor outputs and the mission's setpoint; it returns per-motor thrusts
[N] and the arming state.

``TruthAutopilot`` is the truth-fed stand-in (``vaa sim``'s default stack): a
PD position / velocity controller with a geometric attitude loop that reads
**ground truth** (``StepOutput.truth``), not the sensors. It exists so the
simulator can be tested and benchmarked closed loop; it is not the paper's
controller and it estimates nothing. (``vaa sim --stack paper`` flies the
project's estimator and controller cores instead: ``vaa_sim.paper_stack``.)
"""

from __future__ import annotations

import math
from typing import Protocol

import numpy as np

from vaa_sim import rotation
from vaa_sim.mission import MODE_VELOCITY, Setpoint
from vaa_sim.params import GRAVITY, VehicleParams
from vaa_sim.rotation import Array
from vaa_sim.simulation import StepOutput


class FlightStack(Protocol):
    """Anything that turns sensor outputs + a setpoint into motor commands.

    A stack may also define ``on_mocap(sample: MocapSample)``: the batch runner
    then calls it with each Vicon pose as it reaches the vehicle (after the
    radio link: 40 Hz, delayed), as mc_quat_pos_control receives it live.
    And ``recorded_topics() -> {topic: (type, qos)}`` with ``take_messages(epoch)
    -> [(topic, cdr bytes, t [s])]``: what it published since the last call,
    stamped ``epoch + t``, which the runner records (its estimator's and
    controller's outputs, as a live recording has them).
    """

    def update(self, out: StepOutput, setpoint: Setpoint) -> tuple[list[float], bool]:
        """Return (motor thrusts [N] as a list of 4 floats, armed) for this physics step."""
        ...


def mixer_matrix(vehicle: VehicleParams) -> Array:
    """A with [T, tau_x, tau_y, tau_z] = A @ motor_thrust (X quadrotor, FRD)."""
    return np.array([
        [1.0, 1.0, 1.0, 1.0],
        [-y for y in vehicle.rotor_y],
        list(vehicle.rotor_x),
        [s * vehicle.moment_coefficient for s in vehicle.rotor_spin],
    ])


class TruthAutopilot:
    """Stand-in flight stack on ground truth (see the module docstring)."""

    def __init__(self, vehicle: VehicleParams, rate: float = 200.0, tilt_limit_deg: float = 35.0):
        """Gains are fixed: position wn 2.5 rad/s, attitude wn 15 rad/s."""
        self.vehicle = vehicle
        self.period = 1.0 / rate
        self._next = 0.0
        self._mix_inv = np.linalg.inv(mixer_matrix(vehicle))
        self._j = np.array(vehicle.inertia)
        self._tilt_cos = math.cos(math.radians(tilt_limit_deg))
        self._integral = np.zeros(3)
        self._thrust = [0.0, 0.0, 0.0, 0.0]
        self._armed = False

    def update(self, out: StepOutput, setpoint: Setpoint) -> tuple[list[float], bool]:
        """Recompute at the controller rate when a truth sample is present."""
        if out.truth is None or out.t + 1e-9 < self._next:
            return self._thrust, self._armed
        self._next = out.t + self.period - 1e-6
        s = out.truth.state
        if setpoint.motor_test is not None:
            return self._motor_test(setpoint)
        self._armed = setpoint.armed and not (setpoint.land and s.landed)
        if not self._armed:
            self._integral[:] = 0.0
            self._thrust = [0.0, 0.0, 0.0, 0.0]
            return self._thrust, False
        m = self.vehicle.mass
        if setpoint.mode == MODE_VELOCITY:
            acc = -3.0 * (s.velocity_ned - setpoint.velocity_ned)
        else:
            e_p = s.position_ned - setpoint.position_ned
            e_v = s.velocity_ned - setpoint.velocity_ned
            if not s.landed:
                self._integral = np.clip(self._integral + e_p * self.period, -2.0, 2.0)
            acc = setpoint.acceleration_ned - 6.25 * e_p - 4.5 * e_v - 1.5 * self._integral
        force = m * (acc - np.array([0.0, 0.0, GRAVITY]))     # desired -T z_b (NED)
        z_b = -force / np.linalg.norm(force)
        r = rotation.rotation_matrix(s.q_ned_frd)
        if z_b[2] < self._tilt_cos:                            # tilt limit
            horiz = z_b[:2] / max(np.linalg.norm(z_b[:2]), 1e-9)
            sin_t = math.sqrt(1.0 - self._tilt_cos ** 2)
            z_b = np.array([horiz[0] * sin_t, horiz[1] * sin_t, self._tilt_cos])
            # saturated: hold the height first (the vertical force), give up the horizontal
            thrust = max(0.0, float(-force[2]) / max(float(r[2, 2]), 0.5))
        else:
            thrust = max(0.0, float(-force @ r[:, 2]))
        x_c = np.array([math.cos(setpoint.yaw), math.sin(setpoint.yaw), 0.0])
        y_b = rotation.cross(z_b, x_c)
        y_b /= np.linalg.norm(y_b)
        r_d = np.column_stack([rotation.cross(y_b, z_b), y_b, z_b])
        e_m = 0.5 * (r_d.T @ r - r.T @ r_d)
        e_r = np.array([e_m[2, 1], e_m[0, 2], e_m[1, 0]])
        w = s.omega_frd
        torque = self._j * (-225.0 * e_r - 24.0 * w) + rotation.cross(w, self._j * w)
        self._thrust = self._mix(thrust, torque).tolist()
        return self._thrust, True

    def _motor_test(self, setpoint: Setpoint) -> tuple[list[float], bool]:
        """Each motor in turn: a triangle up to peak x the hover share, the others at 10 %."""
        tau, duration, peak = setpoint.motor_test
        self._armed = setpoint.armed
        if not self._armed:
            self._thrust = [0.0, 0.0, 0.0, 0.0]
            return self._thrust, False
        share = self.vehicle.mass * GRAVITY / 4.0
        slot = duration / 4.0
        k = min(3, int(tau // slot))
        phase = (tau - k * slot) / slot                       # 0 .. 1 within the slot
        ramp = 1.0 - abs(2.0 * phase - 1.0)
        self._thrust = [0.1 * share] * 4
        self._thrust[k] = (0.1 + (peak - 0.1) * ramp) * share
        return self._thrust, True

    def _mix(self, thrust: float, torque: Array) -> Array:
        """Motor thrusts with flight-controller priorities: roll/pitch, collective, then yaw.

        Roll and pitch are mixed with the collective shifted (all motors together)
        back into range; the yaw torque is then added only as far as it fits.
        """
        low, high = self.vehicle.min_thrust, self.vehicle.max_thrust
        cmd = self._mix_inv @ np.array([thrust, torque[0], torque[1], 0.0])
        if cmd.min() < low:
            cmd = cmd + (low - cmd.min())
        if cmd.max() > high:
            cmd = cmd - (cmd.max() - high)
        yaw = self._mix_inv[:, 3] * torque[2]
        scale = 1.0
        for c, y in zip(cmd, yaw, strict=True):
            if y > 0.0 and c + y > high:
                scale = min(scale, max(0.0, (high - c) / y))
            elif y < 0.0 and c + y < low:
                scale = min(scale, max(0.0, (low - c) / y))
        return np.clip(cmd + scale * yaw, low, high)
