"""The real flight stack in a batch simulation: av_estimator + mc_att_vel_controller cores.

Plugs into ``vaa_sim.flight_stack.FlightStack``: sensors -> AvEstimator (with
mc_quat_pos_control's MocapVelocity on the Vicon poses that reach the
vehicle) -> FlightController -> motor thrusts. Nothing reads ground truth.
Arming follows the mission; a landing disarms once the estimator detects the
ground for 0.5 s.

Its outputs are recorded as the live nodes publish them: the estimator's state
and odometry at the IMU rate, mc_quat_pos_control's velocity measurements,
and the controller's status at 20 Hz (``recorded_topics``, ``take_messages``).
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np

from vaa_common.qos import CONTROL
from vaa_common.ros_cdr import CdrPacker, stamp_parts
from vaa_controller.fallback import AttitudeOnlyLanding
from vaa_controller.flight_controller import (
    FRAME_WORLD,
    YAW_ANGLE,
    FlightController,
    FlightControlParams,
    Setpoint,
)
from vaa_controller.supervisor import MODE_AUTO_POSITION, MODE_AUTO_VELOCITY, MODE_LAND
from vaa_estimator import conversions
from vaa_estimator.av_estimator import AvEstimator, VelocityInput
from vaa_estimator.mocap_velocity import MocapVelocity, MocapVelocityParams
from vaa_estimator.params import EstimatorParams
from vaa_sim.mission import MODE_VELOCITY
from vaa_sim.mission import Setpoint as MissionSetpoint
from vaa_sim.sensors import MocapSample
from vaa_sim.simulation import StepOutput

STATUS_PERIOD = 0.05      # [s] ControllerStatus at 20 Hz, as the node


class EstimatorControllerStack:
    """FlightStack made of the project's estimator and controller cores."""

    def __init__(self, estimator: EstimatorParams | None = None,
                 control: FlightControlParams | None = None,
                 estimator_failure_time: float | None = None):
        """Build the cores; ``estimator_failure_time`` [s]: the estimator dies then."""
        self.estimator = AvEstimator(estimator)
        self.failure_time = estimator_failure_time
        p = control or FlightControlParams()
        self.fallback = AttitudeOnlyLanding(p.velocity.mass, 0.5, p.velocity.thrust_min,
                                            p.velocity.thrust_max)
        self._imu_t: float | None = None
        self.fallback_ground_since: float | None = None
        self.mocap = MocapVelocity(MocapVelocityParams())
        self.controller = FlightController(control)
        self._thrust = [0.0, 0.0, 0.0, 0.0]
        self._armed = False
        self._ground_since: float | None = None
        self._t_prev: float | None = None
        self.last_estimate = None
        self._state_enc = conversions.EstimatorEncoder()
        self._vel_enc = conversions.VelocityEncoder()
        self._status_enc = CdrPacker('vaa_msgs/msg/ControllerStatus',
                                     {'header.frame_id': '', 'message': ''})
        self._outbox: list[tuple[str, object, float]] = []   # (topic, what, t) until taken
        self._next_status = 0.0
        self._last_cmd = None

    def recorded_topics(self) -> dict[str, tuple[str, object]]:
        """What this stack publishes, for the batch recorder."""
        return {'/uav/velocity/measured': ('vaa_msgs/msg/VelocityMeasurement', CONTROL),
                '/uav/estimator/state': ('vaa_msgs/msg/EstimatorState', CONTROL),
                '/uav/estimator/odom': ('nav_msgs/msg/Odometry', CONTROL),
                '/uav/control/status': ('vaa_msgs/msg/ControllerStatus', CONTROL)}

    def take_messages(self, epoch: float) -> list[tuple[str, bytes, float]]:
        """The messages published since the last call, serialised and stamped epoch + t."""
        out = []
        for topic, what, t in self._outbox:
            if topic == '/uav/estimator/state':
                stamped = dataclass_at(what, epoch)
                out.append((topic, self._state_enc.state(stamped), t))
                out.append(('/uav/estimator/odom', self._state_enc.odom(stamped), t))
                continue
            if topic == '/uav/velocity/measured':
                data = self._vel_enc.mocap(dataclass_at(what, epoch))
            else:
                data = self._status_enc.pack((*stamp_parts(epoch + t), *what))
            out.append((topic, data, t))
        self._outbox.clear()
        return out

    def on_mocap(self, sample: MocapSample) -> None:
        """A Vicon pose reached the vehicle: velocity measurement for the estimator."""
        res = self.mocap.update(sample.t, sample.position_ned, sample.q_ned_frd)
        if res.accepted:
            self._outbox.append(('/uav/velocity/measured', res, sample.t))
            self.estimator.velocity(VelocityInput(
                t=sample.t - res.delay,
                velocity_ned=tuple(float(v) for v in res.velocity_ned) if res.valid else None,
                q_ned_frd=tuple(float(v) for v in res.q_ned_frd),
                position_ned=tuple(float(v) for v in res.position_ned), t_pose=sample.t))

    def update(self, out: StepOutput, setpoint: MissionSetpoint) -> tuple[list[float], bool]:
        """Estimator on every IMU sample, controller right after it."""
        est = self.estimator
        if out.mag is not None:
            est.mag(out.mag[0], out.mag[1])
        if out.esc is not None:
            est.esc(out.esc.t, out.esc.current)
        if out.imu is None:
            return self._thrust, self._armed
        t = out.imu.t
        if self.failure_time is not None and t >= self.failure_time:
            return self._fly_fallback(t, out.imu.gyro_frd, out.imu.accel_frd)
        o = est.imu(t, out.imu.gyro_frd, out.imu.accel_frd)
        self.last_estimate = o
        self._outbox.append(('/uav/estimator/state', o, t))
        if t + 1e-9 >= self._next_status:
            self._next_status = t + STATUS_PERIOD
            self._outbox.append(('/uav/control/status', self._status(setpoint, est.on_ground),
                                 t))
        dt = 0.005 if self._t_prev is None else t - self._t_prev
        self._t_prev = t
        want_armed = setpoint.armed and o.initialized
        if setpoint.land and est.on_ground:
            self._ground_since = t if self._ground_since is None else self._ground_since
            if t - self._ground_since > 0.5:
                want_armed = False
        else:
            self._ground_since = None
        if want_armed and not self._armed:
            self.controller.reset()
        self._armed = want_armed
        if not self._armed:
            self._thrust = [0.0, 0.0, 0.0, 0.0]
            return self._thrust, False
        sp = Setpoint(mode=setpoint.mode, frame=FRAME_WORLD,
                      position=tuple(float(v) for v in setpoint.position_ned),
                      velocity=tuple(float(v) for v in setpoint.velocity_ned),
                      acceleration=tuple(float(v) for v in setpoint.acceleration_ned),
                      yaw_mode=YAW_ANGLE, yaw=setpoint.yaw)
        cmd = self.controller.update(dt, sp, o.q_ned_frd, o.angular_velocity_frd,
                                     o.velocity_world_ned, o.velocity_body_frd, o.position_ned)
        self._thrust = [float(v) for v in np.asarray(cmd.motor_thrust)]
        self._last_cmd = cmd
        self.fallback.seed(o.q_ned_frd, o.velocity_world_ned, o.gyro_bias, o.accel_bias)
        return self._thrust, True

    def _status(self, setpoint: MissionSetpoint, on_ground: bool) -> tuple:
        """The values of a ControllerStatus after its stamp (the node's fields)."""
        mode = (MODE_LAND if setpoint.land else
                MODE_AUTO_VELOCITY if setpoint.mode == MODE_VELOCITY else MODE_AUTO_POSITION)
        cmd = self._last_cmd
        if cmd is None or not self._armed:
            zero = (0.0, 0.0, 0.0)
            return (mode, self._armed, on_ground, 0, *zero, *zero, 0.0, 0.0, 0, 0)
        _, qx, qy, _ = cmd.q_d
        tilt = math.acos(max(-1.0, min(1.0, 1.0 - 2.0 * (qx * qx + qy * qy))))
        return (mode, True, on_ground, 0, *(float(v) for v in cmd.error_frd),
                *(float(v) for v in cmd.delta_hat), float(cmd.thrust), tilt,
                int(cmd.saturation) & 0xFF, 0)

    def _fly_fallback(self, t: float, gyro, accel) -> tuple[list[float], bool]:
        """The node's attitude-only landing on raw IMU samples after the estimator died."""
        dt = 0.005 if self._t_prev is None else t - self._t_prev
        self._t_prev = t
        if not self._armed:
            return [0.0] * 4, False
        fb = self.fallback
        fb.propagate(dt, gyro, accel)
        motors = self.controller.update_attitude_only(dt, fb)
        hover = self.controller.p.velocity.mass * 9.80665
        if fb.landed(hover):
            self.fallback_ground_since = self.fallback_ground_since or t
            if t - self.fallback_ground_since >= 1.0:
                self._armed = False
                return [0.0] * 4, False
        else:
            self.fallback_ground_since = None
        self._thrust = [float(v) for v in motors]
        return self._thrust, True


def dataclass_at(value, epoch: float):
    """A copy of an estimator/mocap output whose ``t`` [s] is moved by ``epoch``."""
    return dataclasses.replace(value, t=value.t + epoch)
