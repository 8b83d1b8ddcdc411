"""The ``mc_att_vel_controller`` node: supervisor + flight controller on the estimator.

Runs once per /uav/estimator/state message (the IMU rate, 200 Hz; its
``angular_velocity`` is the bias-corrected gyro of that IMU sample):
Supervisor (arming, failsafes, RC manual mode) -> FlightController (position
loop, reference model, the paper's velocity controller, attitude controller,
mixer). While the estimate is stale or invalid it runs on /uav/imu instead:
an attitude-only landing dead-reckoned from the last good estimate
(fallback.py). The dead reckoning runs on every IMU sample; when no estimate
has come for ``BRIDGE_GAP`` s it also flies the last attitude setpoint and
thrust on it, so the attitude loop never runs open while the estimate is
late or, for ``estimator_timeout``, after the estimator died. Subscribes
/uav/estimator/state (raw, ros_io; its position_world is the position), /uav/imu
(FLU), /uav/setpoint, /uav/command, /uav/rc; publishes /uav/actuators (per-motor
thrust, N, at the estimator rate), /uav/control/attitude_setpoint (while
subscribed) and
/uav/control/status (20 Hz). Parameters: vaa_controller.params (units,
ranges) and config/mc_att_vel_controller.yaml; read once at start.
Touchdown: in LAND, a commanded thrust below 70 % of hover with
|v_z| < 0.15 m/s counts as on the ground.
"""

from __future__ import annotations

import dataclasses
import math

from geometry_msgs.msg import Vector3
from rcl_interfaces.msg import FloatingPointRange, ParameterDescriptor
from rclpy.node import Node
from sensor_msgs.msg import Imu

from vaa_common.frames import flu_to_frd
from vaa_common.qos import CONTROL, SENSOR
from vaa_common.ros_local import CachedCount, LocalPublisher, create_local_subscription
from vaa_common.ros_node import run_node
from vaa_common.ros_raw import ImuDecoder
from vaa_controller.fallback import AttitudeOnlyLanding
from vaa_controller.flight_controller import FlightController, Setpoint
from vaa_controller.params import RANGES, ControllerParams
from vaa_controller.ros_io import CommandEncoder, EstimatorSample, RcDecoder, StateDecoder
from vaa_controller.supervisor import MODE_LAND, Supervisor
from vaa_controller.velocity_controller import GRAVITY
from vaa_msgs.msg import (
    ActuatorCommand,
    AttitudeSetpoint,
    ControllerStatus,
    EstimatorState,
    RcInput,
    TrajectorySetpoint,
    VehicleCommand,
)

#: [s] of IMU samples without an estimate after which the attitude loop is
#: flown on the IMU dead reckoning until the next estimate (4 samples at 200 Hz).
BRIDGE_GAP = 0.02


def _descriptor(name: str) -> ParameterDescriptor:
    if name not in RANGES:
        return ParameterDescriptor(description="velocity law: 'paper' (Sec. 4) or 'pid'",
                                   read_only=True)
    low, high, text = RANGES[name]
    return ParameterDescriptor(description=text, read_only=True, floating_point_range=[
        FloatingPointRange(from_value=float(low), to_value=float(high))])


def _v(msg: Vector3) -> tuple[float, float, float]:
    return (msg.x, msg.y, msg.z)


class McAttVelControllerNode(Node):
    """Thin wrapper around Supervisor + FlightController."""

    def __init__(self, **node_options) -> None:
        """Declare parameters, build the cores, create the topics."""
        super().__init__('mc_att_vel_controller', **node_options)
        values = {}
        for f in dataclasses.fields(ControllerParams):
            values[f.name] = self.declare_parameter(f.name, f.default,
                                                    _descriptor(f.name)).value
        params = ControllerParams(**values)
        flight, supervisor, self.estimator_timeout = params.build()
        self.supervisor = Supervisor(supervisor)
        self.hover = params.mass * GRAVITY
        self.controller = FlightController(flight)
        self.fallback = AttitudeOnlyLanding(params.mass, params.land_speed, params.thrust_min,
                                            params.thrust_max)
        self.get_logger().info(
            f'velocity law {params.velocity_law}, mass {params.mass} kg, tilt limit '
            f'{params.tilt_max_deg} deg, setpoint hold/land after '
            f'{params.setpoint_hold_timeout}/{params.setpoint_land_timeout} s')
        # in a process group the simulator gets the command by a direct call (ros_local)
        self.act_pub = LocalPublisher(self, ActuatorCommand, '/uav/actuators', CONTROL)
        self.att_pub = self.create_publisher(AttitudeSetpoint, '/uav/control/attitude_setpoint',
                                             CONTROL)
        self._att_heard = CachedCount(self.att_pub)
        self.status_pub = self.create_publisher(ControllerStatus, '/uav/control/status', CONTROL)
        # The 200 Hz streams and the RC come raw and are decoded by ros_io (no rclpy message
        # objects); in a process group with the estimator the estimate comes by a direct call.
        self._decode_state, self._decode_imu = StateDecoder(), ImuDecoder()
        self._decode_rc = RcDecoder()
        self._encode = CommandEncoder()
        create_local_subscription(self, EstimatorState, '/uav/estimator/state',
                                  self.state_callback, CONTROL)
        self.create_subscription(TrajectorySetpoint, '/uav/setpoint', self.setpoint_callback,
                                 CONTROL)
        self.create_subscription(VehicleCommand, '/uav/command', self.command_callback, CONTROL)
        self.create_subscription(RcInput, '/uav/rc', self.rc_callback, SENSOR, raw=True)
        self.create_subscription(Imu, '/uav/imu', self.imu_callback, SENSOR, raw=True)
        self._imu_t: float | None = None
        self._state_t = -math.inf
        self._on_imu = False
        self.create_timer(0.05, self.status_callback)
        self._state: EstimatorSample | None = None
        self._state_wall = -math.inf
        self._t_prev: float | None = None
        self._last = None
        self._landed_since: float | None = None
        self._decision = None

    def _now(self) -> float:
        return self.get_clock().now().nanoseconds * 1e-9

    def _estimator_ok(self, now: float) -> bool:
        """Initialised, running, and fresh: by arrival time and against the IMU's own stamps.

        The estimate's stamp is the stamp of its IMU sample, so comparing it with
        the newest IMU stamp needs no clock agreement between machines; it also
        makes a late, queued estimate (a dead estimator's last words) stale.
        """
        s = self._state
        if s is None or not s.initialized or s.status not in (2, 3):
            return False
        if now - self._state_wall > self.estimator_timeout:
            return False
        return self._imu_t is None or self._imu_t - self._state_t <= self.estimator_timeout

    def _landed(self) -> bool:
        s, last = self._state, self._last
        if self._decision is not None and self._decision.attitude_only:
            return self.fallback.landed(self.hover)
        if s is None:
            return True
        if last is None:                   # not flying yet: on the ground
            return True
        return last.thrust < 0.7 * self.hover and abs(s.velocity_world[2]) < 0.15

    def imu_callback(self, data: bytes) -> None:
        """Dead-reckon on the raw IMU; fly the attitude-only landing while the estimate is bad.

        The dead reckoning runs on every sample, so it is current when it takes over.
        """
        imu = self._decode_imu(data)
        t = imu.t
        dt = 0.0 if self._imu_t is None else min(0.05, max(0.0, t - self._imu_t))
        self._imu_t = t
        self.fallback.propagate(dt, flu_to_frd(imu.gyro_flu), flu_to_frd(imu.accel_flu), t=t)
        now = self._now()
        if self._estimator_ok(now):
            if t - self._state_t > BRIDGE_GAP:
                self._bridge(imu.stamp_ns, t, dt)
            return                                     # the estimator path flies
        if self.supervisor.armed and not self.supervisor.killed and not self._on_imu:
            s = self._state
            self.get_logger().warning(
                'estimate unusable: '
                + ('none' if s is None else
                   f'initialized {s.initialized}, status {s.status}, '
                   f'{now - self._state_wall:.3f} s since the last one, IMU '
                   f'{(self._imu_t or 0.0) - self._state_t:.3f} s ahead of it'))
        self._on_imu = True
        self._step(imu.stamp_ns, now, False, dt)

    def _bridge(self, stamp_ns: int, t: float, dt: float) -> None:
        """Estimates are late: hold the last attitude setpoint and thrust on the IMU.

        Without this the motors would keep their last command, residual
        torque included, until the estimate counts as stale
        (``estimator_timeout``, 0.5 s), and a vehicle whose estimator died
        could tilt by tens of degrees before the attitude-only landing
        starts. The velocity loop resumes with the next estimate.
        """
        d, last = self._decision, self._last
        if (last is None or d is None or not d.motors_on or d.attitude_only
                or not self.supervisor.armed or self.supervisor.killed
                or not self.fallback.seeded):
            return
        motors = self.controller.hold_attitude(dt, self.fallback, last.q_d, last.thrust)
        self._t_prev = t                   # the next estimate step covers only what follows
        self._publish_motors(stamp_ns, motors, True)

    def setpoint_callback(self, msg: TrajectorySetpoint) -> None:
        """Validate and store a setpoint; a refusal is logged with its reason."""
        sp = Setpoint(msg.mode, msg.frame, _v(msg.position), _v(msg.velocity),
                      _v(msg.acceleration), msg.yaw_mode, msg.yaw, msg.yaw_rate)
        if not self.supervisor.setpoint(self._now(), sp):
            self.get_logger().warning(self.supervisor.message, throttle_duration_sec=1.0)

    def rc_callback(self, data: bytes) -> None:
        """Keep the latest RC sample (manual mode, arming throttle check)."""
        channels, valid = self._decode_rc(data)
        self.supervisor.rc(self._now(), channels, valid)

    def command_callback(self, msg: VehicleCommand) -> None:
        """ARM / DISARM / KILL."""
        now = self._now()
        aided = self._state is not None and self._state.status == EstimatorState.STATUS_OK
        ok = self.supervisor.command(now, msg.command, self._estimator_ok(now), self._landed(),
                                     self.supervisor.rc_throttle(now), aided=aided)
        if ok:      # two call sites: rclpy refuses two severities from one
            self.get_logger().info(self.supervisor.message)
        else:
            self.get_logger().warning(self.supervisor.message)
        if msg.command == VehicleCommand.KILL:
            stamp = msg.header.stamp
            self._publish_motors(stamp.sec * 1_000_000_000 + stamp.nanosec, (0.0,) * 4, False)
        if ok and msg.command == VehicleCommand.ARM:
            self.controller.reset()
            self._last = None

    def state_callback(self, data: bytes) -> None:
        """One control step per estimate (a bad estimate leaves the step to the IMU path)."""
        msg = self._decode_state(data)
        t = msg.t
        if t <= self._state_t:
            return                                     # out of order or repeated: ignore
        now = self._now()
        self._state, self._state_wall, self._state_t = msg, now, t
        dt = 0.005 if self._t_prev is None else min(0.05, max(1e-4, t - self._t_prev))
        self._t_prev = t
        ok = self._estimator_ok(now)
        self.supervisor.estimator(msg.initialized, msg.aiding_resets)
        if ok:
            self._on_imu = False
            self.fallback.seed(msg.q_ned_frd, msg.velocity_world, msg.gyro_bias, msg.accel_bias,
                               t=t)
            self._step(msg.stamp_ns, now, True, dt)

    def _step(self, stamp_ns: int, now: float, ok: bool, dt: float) -> None:
        """Supervisor decision and one control step."""
        msg = self._state
        position = msg.position_world if msg is not None else (0.0, 0.0, 0.0)
        decision = self.supervisor.decide(now, ok, self._landed() and self._in_land(), position)
        if self._decision is not None and decision.mode != self._decision.mode:
            self.get_logger().info(f'mode {decision.mode}, failsafe {decision.failsafe}: '
                                   f'{self.supervisor.message}')
        self._decision = decision
        if decision.reset_integrators:
            self.controller.reset()
        if not decision.motors_on:
            self._last = None
            self._publish_motors(stamp_ns, (0.0, 0.0, 0.0, 0.0), False)
            return
        if decision.attitude_only:
            if not self.fallback.seeded:               # never had an estimate: cannot fly
                self._publish_motors(stamp_ns, (0.0, 0.0, 0.0, 0.0), False)
                return
            motors = self.controller.update_attitude_only(dt, self.fallback)
            self._publish_motors(stamp_ns, motors, True)
            return
        if decision.manual is not None:
            out = self.controller.update_manual(dt, decision.manual, msg.q_ned_frd,
                                                msg.angular_velocity, msg.velocity_world,
                                                msg.velocity_body)
        else:
            out = self.controller.update(dt, decision.setpoint, msg.q_ned_frd,
                                         msg.angular_velocity, msg.velocity_world,
                                         msg.velocity_body, msg.position_world)
        self._last = out
        self._publish_motors(stamp_ns, out.motor_thrust, True)
        if self._att_heard.get():                      # observability only: when heard
            self.att_pub.publish(self._encode.attitude(stamp_ns, out.q_d, out.thrust))

    def _in_land(self) -> bool:
        return self._decision is not None and self._decision.mode == MODE_LAND

    def _publish_motors(self, stamp_ns: int, thrust, armed: bool) -> None:
        self.act_pub.publish(self._encode.actuators(stamp_ns, thrust, armed))

    def status_callback(self) -> None:
        """20 Hz ControllerStatus."""
        d, last = self._decision, self._last
        msg = ControllerStatus()
        msg.header.stamp = self.get_clock().now().to_msg()
        msg.armed = self.supervisor.armed
        msg.landed = bool(self._landed())
        msg.mode = d.mode if d is not None else 0
        msg.failsafe = d.failsafe if d is not None else 0
        if last is not None:
            msg.velocity_error = Vector3(x=float(last.error_frd[0]), y=float(last.error_frd[1]),
                                         z=float(last.error_frd[2]))
            msg.integrator = Vector3(x=float(last.delta_hat[0]), y=float(last.delta_hat[1]),
                                     z=float(last.delta_hat[2]))
            msg.thrust = float(last.thrust)
            _, qx, qy, _ = last.q_d
            msg.tilt = math.acos(max(-1.0, min(1.0, 1.0 - 2.0 * (qx * qx + qy * qy))))
            msg.saturation = int(last.saturation) & 0xFF
        msg.rejected_setpoints = self.supervisor.rejected_setpoints
        msg.message = self.supervisor.message
        self.status_pub.publish(msg)


NODE_CLASS = McAttVelControllerNode  # the class a process group (vaa_launch.ros_container) builds


def main(args=None) -> None:
    """Run the node until SIGINT; exit code 2 on bad parameters."""
    run_node(McAttVelControllerNode, 'mc_att_vel_controller', args,
             config_errors=(ValueError,))


if __name__ == '__main__':
    main()
