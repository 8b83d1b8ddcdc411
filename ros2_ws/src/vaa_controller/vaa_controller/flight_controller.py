"""mc_att_vel_controller's core: setpoints (or RC sticks) to motor thrusts.

Setpoint -> position loop -> velocity reference model (velocity setpoints
only) -> velocity controller -> attitude controller -> mixer; manual flight
(``update_manual``, manual.py) skips the outer loops. Arming and failsafes
are the supervisor's (supervisor.py). Frames: world
{A} NED, heading frame {C} (NED rotated about down by the vehicle's yaw),
body {B} FRD. A setpoint (vaa_msgs/TrajectorySetpoint
semantics) is converted to a desired ground velocity in the body frame:
position modes go through a P loop with velocity feed-forward
(``v_d = v_ff + Kp_pos (p_d - p)``, limited to ``v_max_xy``/``v_max_z``),
velocity mode uses the velocity directly (rotated from its frame). The
velocity controller (Sec. 4) gives q_d and T_d; the attitude controller
gives the torque; the mixer the motor thrusts.
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np

from vaa_common import codes
from vaa_common.rotations import cross, rotation_matrix, yaw_of_quaternion
from vaa_controller.attitude_controller import AttitudeController, AttitudeControlParams
from vaa_controller.fallback import AttitudeOnlyLanding
from vaa_controller.manual import ManualCommand, quaternion_from_euler
from vaa_controller.mixer import Mixer, MixerGeometry
from vaa_controller.pid_velocity_controller import PidVelocityController, PidVelocityParams
from vaa_controller.reference_model import VelocityReference
from vaa_controller.velocity_controller import (
    VelocityController,
    VelocityControlParams,
)

_SP = codes.TrajectorySetpoint
MODE_POSITION, MODE_VELOCITY = _SP.MODE_POSITION, _SP.MODE_VELOCITY
MODE_POSITION_VELOCITY = _SP.MODE_POSITION_VELOCITY
YAW_HOLD, YAW_ANGLE, YAW_RATE = _SP.YAW_HOLD, _SP.YAW_ANGLE, _SP.YAW_RATE
FRAME_WORLD, FRAME_HEADING, FRAME_BODY = _SP.FRAME_WORLD, _SP.FRAME_HEADING, _SP.FRAME_BODY


@dataclasses.dataclass(frozen=True)
class Setpoint:
    """A validated setpoint (TrajectorySetpoint semantics, NED/FRD, SI)."""

    mode: int
    frame: int = FRAME_WORLD
    position: tuple[float, float, float] = (0.0, 0.0, 0.0)
    velocity: tuple[float, float, float] = (0.0, 0.0, 0.0)
    acceleration: tuple[float, float, float] = (0.0, 0.0, 0.0)
    yaw_mode: int = YAW_HOLD
    yaw: float = 0.0
    yaw_rate: float = 0.0


@dataclasses.dataclass(frozen=True)
class FlightControlParams:
    """Outer-loop gains and limits plus the inner controllers' parameters."""

    velocity: VelocityControlParams = dataclasses.field(default_factory=VelocityControlParams)
    attitude: AttitudeControlParams = dataclasses.field(default_factory=AttitudeControlParams)
    mixer: MixerGeometry = dataclasses.field(default_factory=MixerGeometry)
    kp_position: tuple[float, float, float] = (1.5, 1.5, 1.5)   # [1/s]
    v_max_xy: float = 3.0                                      # [m/s]
    v_max_z: float = 1.5                                       # [m/s]
    #: 'paper': the Lyapunov controller of Sec. 4; 'pid': the PX4-style baseline
    velocity_law: str = 'paper'
    #: [rad/s] natural frequency of the velocity reference model (reference_model.py)
    velocity_reference_wn: float = 5.0
    pid: PidVelocityParams = dataclasses.field(default_factory=PidVelocityParams)

    def __post_init__(self) -> None:
        """Validate the outer loop and the choice of velocity law."""
        if self.velocity_law not in ('paper', 'pid'):
            raise ValueError(f"velocity_law must be 'paper' or 'pid', not {self.velocity_law!r}")
        if not (all(k > 0 for k in self.kp_position) and self.v_max_xy > 0
                and self.v_max_z > 0):
            raise ValueError(f'invalid position-loop parameters: {self}')


@dataclasses.dataclass(frozen=True)
class ControlOutput:
    """Motor thrusts and what produced them."""

    motor_thrust: np.ndarray          # [N]
    q_d: tuple[float, float, float, float]
    thrust: float                     # [N]
    v_d_ned: np.ndarray               # [m/s]
    error_frd: np.ndarray             # [m/s]
    delta_hat: np.ndarray             # [m/s^2]
    saturation: int


def _rot_z(yaw: float, v) -> np.ndarray:
    c, s = math.cos(yaw), math.sin(yaw)
    return np.array([c * v[0] - s * v[1], s * v[0] + c * v[1], v[2]])


class FlightController:
    """One ``update`` per estimator sample (200 Hz)."""

    def __init__(self, params: FlightControlParams | None = None):
        """Build the inner controllers."""
        self.p = params or FlightControlParams()
        self.velocity: VelocityController | PidVelocityController = (
            VelocityController(self.p.velocity) if self.p.velocity_law == 'paper'
            else PidVelocityController(self.p.pid))
        self.attitude = AttitudeController(self.p.attitude)
        self.mixer = Mixer(self.p.mixer)
        self.reference = VelocityReference(self.p.velocity_reference_wn)
        self._yaw_hold: float | None = None
        self._v_d_prev: np.ndarray | None = None

    def reset(self) -> None:
        """Clear integrators and the held yaw (arming, mode change)."""
        self.velocity.reset()
        self.attitude.reset()
        self.reference.active = False
        self._yaw_hold = None
        self._v_d_prev = None

    def desired_velocity_ned(self, sp: Setpoint, q, position_ned) -> tuple[np.ndarray, float]:
        """(v_d in NED [m/s], feed-forward acceleration along it is handled by the caller)."""
        yaw = yaw_of_quaternion(q)
        r = rotation_matrix(q)

        def to_world(v):
            if sp.frame == FRAME_HEADING:
                return _rot_z(yaw, v)
            if sp.frame == FRAME_BODY:
                return r @ np.asarray(v, float)
            return np.asarray(v, float)

        v = np.zeros(3)
        if sp.mode in (MODE_VELOCITY, MODE_POSITION_VELOCITY):
            v = to_world(sp.velocity)
        if sp.mode in (MODE_POSITION, MODE_POSITION_VELOCITY):
            target = np.asarray(sp.position, float)
            if sp.frame != FRAME_WORLD:   # an offset in the heading/body frame
                target = np.asarray(position_ned, float) + to_world(sp.position)
            v = v + np.asarray(self.p.kp_position) * (target - np.asarray(position_ned, float))
        horizontal = math.hypot(v[0], v[1])
        if horizontal > self.p.v_max_xy:
            v[:2] *= self.p.v_max_xy / horizontal
        v[2] = min(self.p.v_max_z, max(-self.p.v_max_z, v[2]))
        return v, yaw

    def update(self, dt: float, sp: Setpoint, q, omega_frd, v_ned, v_air_frd, position_ned
               ) -> ControlOutput:
        """Setpoint + estimate (q FRD->NED, body rate, NED velocity, air velocity, position)."""
        v_d_ned, yaw = self.desired_velocity_ned(sp, q, position_ned)
        if sp.yaw_mode == YAW_ANGLE:
            yaw_d = sp.yaw
            self._yaw_hold = None
        else:
            if self._yaw_hold is None:
                self._yaw_hold = yaw
            if sp.yaw_mode == YAW_RATE:
                self._yaw_hold += sp.yaw_rate * dt
            yaw_d = self._yaw_hold
        r = rotation_matrix(q)
        a_ff = np.asarray(sp.acceleration, float) if sp.frame == FRAME_WORLD else np.zeros(3)
        if sp.mode == MODE_VELOCITY:
            # velocity commands are steps: shape them, feed the shaped acceleration forward
            if not self.reference.active:
                start = self._v_d_prev if self._v_d_prev is not None else v_ned
                self.reference.reset(start)
            v_d_ned, a_ff = self.reference.update(dt, v_d_ned)
        else:
            self.reference.active = False
        self._v_d_prev = v_d_ned
        v_body = r.T @ np.asarray(v_ned, float)
        v_d_body = r.T @ v_d_ned
        # d/dt (R^T v_d) = R^T a_ff - omega x V_d: the controller's -dV_d - omega x V_d
        # then leaves -R^T a_ff, the feed-forward of the desired world acceleration
        dv_d_body = r.T @ a_ff - cross(np.asarray(omega_frd, float), v_d_body)
        cmd = self.velocity.update(dt, q, omega_frd, v_body, v_air_frd, v_d_body, dv_d_body,
                                   yaw_d)
        torque, _ = self.attitude.update(dt, q, omega_frd, cmd.q_d)
        motors, mix_flags = self.mixer.mix(cmd.thrust, torque)
        return ControlOutput(motors, cmd.q_d, cmd.thrust, v_d_ned, cmd.error_frd,
                             cmd.delta_hat, cmd.saturation | mix_flags)

    def update_manual(self, dt: float, cmd: ManualCommand, q, omega_frd, v_ned, v_air_frd
                      ) -> ControlOutput:
        """Manual flight (manual.py): attitude sticks, or velocity sticks in {C} with stick thrust.

        The heading integrates the yaw-rate stick from the current yaw. With
        velocity sticks the velocity controller flies the horizontal velocity
        (shaped by the reference model) and the stick's thrust replaces T_d;
        the vertical axis has no velocity error (it follows the estimate).
        """
        yaw = yaw_of_quaternion(q)
        if self._yaw_hold is None:
            self._yaw_hold = yaw
        self._yaw_hold = math.remainder(self._yaw_hold + cmd.yaw_rate * dt, 2.0 * math.pi)
        v_ned = np.asarray(v_ned, float)
        omega = np.asarray(omega_frd, float)
        flags = 0
        if cmd.velocity_sticks:
            if not self.reference.active:
                self.reference.reset((v_ned[0], v_ned[1], 0.0))
            v_cmd = _rot_z(yaw, (cmd.velocity_c[0], cmd.velocity_c[1], 0.0))
            v_r, a_r = self.reference.update(dt, v_cmd)
            v_d_ned = np.array([v_r[0], v_r[1], v_ned[2]])
            a_ff = np.array([a_r[0], a_r[1], 0.0])
            r = rotation_matrix(q)
            v_d_body = r.T @ v_d_ned
            dv_d_body = r.T @ a_ff - cross(omega, v_d_body)
            vc = self.velocity.update(dt, q, omega, r.T @ v_ned, v_air_frd, v_d_body,
                                      dv_d_body, self._yaw_hold)
            q_d, error, delta, flags = vc.q_d, vc.error_frd, vc.delta_hat, vc.saturation
        else:
            self.reference.active = False
            q_d = quaternion_from_euler(cmd.roll, cmd.pitch, self._yaw_hold)
            v_d_ned, error, delta = v_ned, np.zeros(3), np.asarray(self.velocity.delta_hat)
        self._v_d_prev = v_d_ned
        torque, _ = self.attitude.update(dt, q, omega, q_d)
        motors, mix_flags = self.mixer.mix(cmd.thrust, torque)
        return ControlOutput(motors, tuple(q_d), float(cmd.thrust), v_d_ned, error,
                             np.asarray(delta).copy(), flags | mix_flags)

    def update_attitude_only(self, dt: float, fallback: AttitudeOnlyLanding) -> np.ndarray:
        """Motor thrusts [N] of the attitude-only landing (fallback.py) on its dead reckoning."""
        q_d, thrust = fallback.command(dt)
        return self.hold_attitude(dt, fallback, q_d, thrust)

    def hold_attitude(self, dt: float, fallback: AttitudeOnlyLanding, q_d, thrust: float
                      ) -> np.ndarray:
        """Motor thrusts [N] flying ``q_d`` and ``thrust`` [N] on the IMU dead reckoning.

        Bridges a gap in the estimates: the attitude loop stays closed on the
        raw gyro while the velocity loop waits (mc_att_vel_controller_node).
        """
        torque, _ = self.attitude.update(dt, tuple(fallback.q), tuple(fallback.omega), q_d)
        motors, _ = self.mixer.mix(thrust, torque)
        return motors
