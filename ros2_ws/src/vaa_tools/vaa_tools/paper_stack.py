"""The real flight stack in a batch simulation: av_estimator + mc_att_vel_controller cores.

Plugs into ``vaa_sim.flight_stack.FlightStack``: sensors -> AvEstimator (with
mc_quat_pos_control's MocapVelocity on the Vicon poses that reach the
vehicle) -> FlightController -> motor thrusts. Nothing reads ground truth.
Arming follows the mission; a landing disarms once the estimator detects the
ground for 0.5 s.
"""

from __future__ import annotations

import numpy as np

from vaa_controller.fallback import AttitudeOnlyLanding
from vaa_controller.flight_controller import (
    FRAME_WORLD,
    YAW_ANGLE,
    FlightController,
    FlightControlParams,
    Setpoint,
)
from vaa_estimator.av_estimator import AvEstimator, VelocityInput
from vaa_estimator.mocap_velocity import MocapVelocity, MocapVelocityParams
from vaa_estimator.params import EstimatorParams
from vaa_sim.mission import Setpoint as MissionSetpoint
from vaa_sim.sensors import MocapSample
from vaa_sim.simulation import StepOutput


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

    def on_mocap(self, sample: MocapSample) -> None:
        """A Vicon pose reached the vehicle: velocity measurement for the estimator."""
        res = self.mocap.update(sample.t, sample.position_ned, sample.q_ned_frd)
        if res.accepted:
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
        self.fallback.seed(o.q_ned_frd, o.velocity_world_ned, o.gyro_bias, o.accel_bias)
        return self._thrust, True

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
