"""The controller node's loop without ROS: which path flies each sample, and what it sends.

Runs once per estimate (the IMU rate, 200 Hz): Supervisor (arming, failsafes,
RC manual mode) -> FlightController (position loop, reference model, the
paper's velocity controller, attitude controller, mixer). While the estimate
is stale or invalid it runs on the IMU instead: an attitude-only landing
dead-reckoned from the last good estimate (:mod:`vaa_controller.fallback`).
The dead reckoning takes every IMU sample; when no estimate has come for
``BRIDGE_GAP`` s it also flies the last attitude setpoint and thrust on it, so
the attitude loop never runs open while the estimate is late or, for
``estimator_timeout``, after the estimator died.

Times: ``t`` is a sample's stamp [s] (the IMU's clock; an estimate carries the
stamp of its IMU sample), ``now`` the node clock [s] at arrival. Frames: NED
world, FRD body, quaternions FRD->NED as (w, x, y, z). Pure: numpy and stdlib,
no clock reads; the node logs :attr:`ControlLoop.notices` and publishes the
returned :class:`MotorCommand`.
"""

from __future__ import annotations

import math
from typing import NamedTuple

import numpy as np

from vaa_common import codes
from vaa_controller.fallback import AttitudeOnlyLanding
from vaa_controller.flight_controller import ControlOutput, FlightController, Setpoint
from vaa_controller.params import ControllerParams
from vaa_controller.supervisor import MODE_LAND, Decision, Supervisor
from vaa_controller.touchdown import on_ground
from vaa_controller.velocity_controller import GRAVITY

#: estimator statuses the controller flies on: OK (aided) and DEGRADED (Filter 1 alone)
USABLE_STATUSES = (codes.EstimatorState.STATUS_OK, codes.EstimatorState.STATUS_DEGRADED)
#: [s] of IMU samples without an estimate after which the attitude loop is
#: flown on the IMU dead reckoning until the next estimate (4 samples at 200 Hz).
BRIDGE_GAP = 0.02
#: [s] longest step the dead reckoning or the control loop integrates at once
DT_MAX = 0.05
#: [s] shortest control step, and the first one (no previous estimate)
ESTIMATE_DT_MIN, ESTIMATE_DT_FIRST = 1e-4, 0.005
MOTORS_OFF = (0.0, 0.0, 0.0, 0.0)

Vec = tuple[float, float, float]
QuatWxyz = tuple[float, float, float, float]


class EstimatorSample(NamedTuple):
    """The fields of vaa_msgs/EstimatorState the controller flies on (NED/FRD, SI)."""

    stamp_ns: int
    t: float                   # [s] the IMU sample's time
    status: int
    initialized: bool
    q_ned_frd: QuatWxyz        # (w, x, y, z)
    velocity_world: Vec        # [m/s] NED, v2
    position_world: Vec        # [m] NED
    velocity_body: Vec         # [m/s] FRD, V1
    angular_velocity: Vec      # [rad/s] FRD, bias-corrected
    gyro_bias: Vec             # [rad/s] FRD
    accel_bias: Vec            # [m/s^2] FRD
    aiding_resets: int


def imu_dt(t_previous: float | None, t: float) -> float:
    """Dead-reckoning step [s] from the previous IMU stamp: 0 at first, in [0, DT_MAX]."""
    return 0.0 if t_previous is None else min(DT_MAX, max(0.0, t - t_previous))


def estimate_dt(t_previous: float | None, t: float) -> float:
    """Control step [s] from the previous step's stamp, in [ESTIMATE_DT_MIN, DT_MAX]."""
    return ESTIMATE_DT_FIRST if t_previous is None else min(DT_MAX, max(ESTIMATE_DT_MIN,
                                                                        t - t_previous))


def estimate_usable(estimate: EstimatorSample | None, arrival_age_s: float,
                    imu_ahead_s: float | None, timeout_s: float) -> bool:
    """Initialised, running, and fresh: by arrival time and against the IMU's own stamps.

    ``arrival_age_s`` is node time since the estimate arrived, ``imu_ahead_s``
    the newest IMU stamp minus the estimate's (None before any IMU sample).
    The estimate's stamp is the stamp of its IMU sample, so comparing it with
    the newest IMU stamp needs no clock agreement between machines; it also
    makes a late, queued estimate (a dead estimator's last words) stale.
    """
    if estimate is None or not estimate.initialized or estimate.status not in USABLE_STATUSES:
        return False
    if arrival_age_s > timeout_s:
        return False
    return imu_ahead_s is None or imu_ahead_s <= timeout_s


def quaternion_tilt(q_wxyz) -> float:
    """Angle [rad] between the body's down axis and the world's of a FRD->NED quaternion."""
    _, qx, qy, _ = q_wxyz
    return math.acos(max(-1.0, min(1.0, 1.0 - 2.0 * (qx * qx + qy * qy))))


class MotorCommand(NamedTuple):
    """What to send on /uav/actuators (and, when ``control`` is set, the attitude setpoint)."""

    stamp_ns: int
    motor_thrust_n: tuple[float, float, float, float] | np.ndarray   # PX4 quadrotor-X order
    armed: bool
    control: ControlOutput | None = None        # the full step's output (velocity loop ran)


class StatusReport(NamedTuple):
    """The fields of vaa_msgs/ControllerStatus (NED/FRD, SI)."""

    armed: bool
    landed: bool
    mode: int
    failsafe: int
    last_control: ControlOutput | None
    tilt_rad: float
    rejected_setpoints: int
    message: str


class ControlLoop:
    """Supervisor + flight controller + attitude-only landing, fed sample by sample."""

    def __init__(self, params: ControllerParams) -> None:
        """Build the cores from validated ``params`` (ValueError when they are not)."""
        flight, supervisor, self.estimator_timeout = params.build()
        self.supervisor = Supervisor(supervisor)
        self.hover_thrust_n = params.mass * GRAVITY
        self.controller = FlightController(flight)
        self.fallback = AttitudeOnlyLanding(params.mass, params.land_speed, params.thrust_min,
                                            params.thrust_max)
        #: (warning, text) lines for the node's log, in order; the node clears it
        self.notices: list[tuple[bool, str]] = []
        self._imu_t: float | None = None                # newest IMU stamp [s]
        self._estimate: EstimatorSample | None = None   # newest estimate, in order
        self._estimate_t = -math.inf                    # its stamp [s]
        self._estimate_arrival = -math.inf              # node time it came [s]
        self._step_t: float | None = None               # stamp the last control step reached
        self._last_control: ControlOutput | None = None  # last full step (None: not flying)
        self._last_decision: Decision | None = None
        self._on_imu = False                            # the IMU path flies (announced once)

    def estimate_ok(self, now: float) -> bool:
        """Whether the newest estimate may be flown on at node time ``now`` [s]."""
        imu_ahead = None if self._imu_t is None else self._imu_t - self._estimate_t
        return estimate_usable(self._estimate, now - self._estimate_arrival, imu_ahead,
                               self.estimator_timeout)

    def landed(self) -> bool:
        """Whether the vehicle counts as on the ground (:mod:`vaa_controller.touchdown`)."""
        decision = self._last_decision
        if decision is not None and decision.attitude_only:
            return self.fallback.landed(self.hover_thrust_n)
        if self._estimate is None or self._last_control is None:   # not flying yet
            return True
        return on_ground(self._last_control.thrust, self.hover_thrust_n,
                         self._estimate.velocity_world[2])

    def on_imu(self, stamp_ns: int, t: float, gyro_frd, accel_frd, now: float
               ) -> MotorCommand | None:
        """Dead-reckon one IMU sample; fly on it while the estimate is late or unusable."""
        dt = imu_dt(self._imu_t, t)
        self._imu_t = t
        self.fallback.propagate(dt, gyro_frd, accel_frd, t=t)
        if self.estimate_ok(now):
            if t - self._estimate_t > BRIDGE_GAP:
                return self._bridge(stamp_ns, t, dt)
            return None                                 # the estimator path flies
        if self.supervisor.armed and not self.supervisor.killed and not self._on_imu:
            self.notices.append((True, self._unusable_reason(now)))
        self._on_imu = True
        return self._step(stamp_ns, now, False, dt)

    def _unusable_reason(self, now: float) -> str:
        s = self._estimate
        return 'estimate unusable: ' + (
            'none' if s is None else
            f'initialized {s.initialized}, status {s.status}, '
            f'{now - self._estimate_arrival:.3f} s since the last one, IMU '
            f'{(self._imu_t or 0.0) - self._estimate_t:.3f} s ahead of it')

    def _bridge(self, stamp_ns: int, t: float, dt: float) -> MotorCommand | None:
        """Estimates are late: hold the last attitude setpoint and thrust on the IMU.

        Without this the motors would keep their last command, residual
        torque included, until the estimate counts as stale
        (``estimator_timeout``, 0.5 s), and a vehicle whose estimator died
        could tilt by tens of degrees before the attitude-only landing
        starts. The velocity loop resumes with the next estimate.
        """
        decision, last = self._last_decision, self._last_control
        if (last is None or decision is None or not decision.motors_on
                or decision.attitude_only or not self.supervisor.armed
                or self.supervisor.killed or not self.fallback.seeded):
            return None
        motors = self.controller.hold_attitude(dt, self.fallback, last.q_d, last.thrust)
        self._step_t = t                   # the next estimate step covers only what follows
        return MotorCommand(stamp_ns, motors, True)

    def on_estimate(self, estimate: EstimatorSample, now: float) -> MotorCommand | None:
        """One control step per estimate (a bad estimate leaves the step to the IMU path)."""
        t = estimate.t
        if t <= self._estimate_t:
            return None                                 # out of order or repeated: ignore
        self._estimate, self._estimate_arrival, self._estimate_t = estimate, now, t
        dt = estimate_dt(self._step_t, t)
        self._step_t = t
        ok = self.estimate_ok(now)
        self.supervisor.estimator(estimate.initialized, estimate.aiding_resets)
        if not ok:
            return None
        self._on_imu = False
        self.fallback.seed(estimate.q_ned_frd, estimate.velocity_world, estimate.gyro_bias,
                           estimate.accel_bias, t=t)
        return self._step(estimate.stamp_ns, now, True, dt)

    def _step(self, stamp_ns: int, now: float, ok: bool, dt: float) -> MotorCommand:
        """Supervisor decision and one control step."""
        s = self._estimate
        position = s.position_world if s is not None else (0.0, 0.0, 0.0)
        previous = self._last_decision
        in_land = previous is not None and previous.mode == MODE_LAND
        decision = self.supervisor.decide(now, ok, self.landed() and in_land, position)
        if previous is not None and decision.mode != previous.mode:
            self.notices.append((False, f'mode {decision.mode}, failsafe {decision.failsafe}: '
                                        f'{self.supervisor.message}'))
        self._last_decision = decision
        if decision.reset_integrators:
            self.controller.reset()
        if not decision.motors_on:
            self._last_control = None
            return MotorCommand(stamp_ns, MOTORS_OFF, False)
        if decision.attitude_only:
            if not self.fallback.seeded:               # never had an estimate: cannot fly
                return MotorCommand(stamp_ns, MOTORS_OFF, False)
            return MotorCommand(stamp_ns, self.controller.update_attitude_only(dt, self.fallback),
                                True)
        assert s is not None
        if decision.manual is not None:
            out = self.controller.update_manual(dt, decision.manual, s.q_ned_frd,
                                                s.angular_velocity, s.velocity_world,
                                                s.velocity_body)
        else:
            out = self.controller.update(dt, decision.setpoint, s.q_ned_frd,
                                         s.angular_velocity, s.velocity_world,
                                         s.velocity_body, s.position_world)
        self._last_control = out
        return MotorCommand(stamp_ns, out.motor_thrust, True, out)

    def on_setpoint(self, now: float, setpoint: Setpoint) -> bool:
        """Validate and store a setpoint; False: refused (``supervisor.message`` says why)."""
        return self.supervisor.setpoint(now, setpoint)

    def on_rc(self, now: float, channels, valid: bool) -> None:
        """Keep the latest RC sample (manual mode, arming throttle check)."""
        self.supervisor.rc(now, channels, valid)

    def on_command(self, now: float, command: int) -> bool:
        """ARM / DISARM / KILL; False: refused (``supervisor.message`` says why)."""
        aided = (self._estimate is not None
                 and self._estimate.status == codes.EstimatorState.STATUS_OK)
        ok = self.supervisor.command(now, command, self.estimate_ok(now), self.landed(),
                                     self.supervisor.rc_throttle(now), aided=aided)
        if ok and command == codes.VehicleCommand.ARM:
            self.controller.reset()
            self._last_control = None
        return ok

    def status(self) -> StatusReport:
        """What /uav/control/status reports now."""
        decision, last = self._last_decision, self._last_control
        return StatusReport(
            armed=self.supervisor.armed, landed=bool(self.landed()),
            mode=decision.mode if decision is not None else 0,
            failsafe=decision.failsafe if decision is not None else 0,
            last_control=last, tilt_rad=quaternion_tilt(last.q_d) if last is not None else 0.0,
            rejected_setpoints=self.supervisor.rejected_setpoints,
            message=self.supervisor.message)
