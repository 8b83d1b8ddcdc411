"""The ``mc_att_vel_controller`` node (issue 5 in progress: no manual/RC mode yet).

Runs once per /uav/estimator/state message (the IMU rate): Supervisor
(arming, failsafes) -> FlightController (position loop, the paper's velocity
controller, attitude controller, mixer). Subscribes /uav/estimator/state,
/uav/estimator/odom (position, map ENU), /uav/setpoint, /uav/command;
publishes /uav/actuators (per-motor thrust, N), /uav/control/attitude_setpoint
and /uav/control/status (20 Hz). Touchdown: in LAND, a commanded thrust
below 70 % of hover with |v_z| < 0.15 m/s counts as on the ground.
"""

from __future__ import annotations

import math

from geometry_msgs.msg import Quaternion, Vector3
from nav_msgs.msg import Odometry
from rcl_interfaces.msg import FloatingPointRange, ParameterDescriptor
from rclpy.node import Node

from vaa_common.frames import enu_to_ned
from vaa_common.qos import CONTROL
from vaa_common.ros_node import run_node
from vaa_controller.flight_controller import FlightController, FlightControlParams, Setpoint
from vaa_controller.supervisor import MODE_LAND, Supervisor, SupervisorParams
from vaa_controller.velocity_controller import GRAVITY, VelocityControlParams
from vaa_msgs.msg import (
    ActuatorCommand,
    AttitudeSetpoint,
    ControllerStatus,
    EstimatorState,
    TrajectorySetpoint,
    VehicleCommand,
)


def _range(text: str, low: float, high: float) -> ParameterDescriptor:
    return ParameterDescriptor(description=text, read_only=True, floating_point_range=[
        FloatingPointRange(from_value=low, to_value=high)])


def _v(msg: Vector3) -> tuple[float, float, float]:
    return (msg.x, msg.y, msg.z)


def _q(msg: Quaternion) -> tuple[float, float, float, float]:
    return (msg.w, msg.x, msg.y, msg.z)


class McAttVelControllerNode(Node):
    """Thin wrapper around Supervisor + FlightController."""

    def __init__(self) -> None:
        """Declare parameters, build the cores, create the topics."""
        super().__init__('mc_att_vel_controller')
        mass = self.declare_parameter('mass', 1.5, _range('[kg] vehicle mass', 0.05, 50.0)).value
        c = self.declare_parameter('drag_coefficient', 0.05,
                                   _range('[s/m] rotor-drag coefficient', 0.0, 1.0)).value
        tilt = self.declare_parameter('tilt_max_deg', 35.0,
                                      _range('[deg] tilt limit', 5.0, 80.0)).value
        self.estimator_timeout = self.declare_parameter(
            'estimator_timeout', 0.1, _range('[s] estimate older than this = invalid',
                                             0.01, 5.0)).value
        sup = SupervisorParams(
            hold_timeout=self.declare_parameter(
                'setpoint_hold_timeout', 0.5, _range('[s] then hold position', 0.05, 10.0)).value,
            land_timeout=self.declare_parameter(
                'setpoint_land_timeout', 5.0, _range('[s] then land', 0.1, 60.0)).value,
            land_speed=self.declare_parameter(
                'land_speed', 0.5, _range('[m/s] descent speed', 0.05, 3.0)).value)
        self.supervisor = Supervisor(sup)
        self.hover = mass * GRAVITY
        self.controller = FlightController(FlightControlParams(
            velocity=VelocityControlParams(mass=mass, drag_coefficient=c,
                                           tilt_max=math.radians(tilt))))
        self.act_pub = self.create_publisher(ActuatorCommand, '/uav/actuators', CONTROL)
        self.att_pub = self.create_publisher(AttitudeSetpoint, '/uav/control/attitude_setpoint',
                                             CONTROL)
        self.status_pub = self.create_publisher(ControllerStatus, '/uav/control/status', CONTROL)
        self.create_subscription(EstimatorState, '/uav/estimator/state', self.state_callback,
                                 CONTROL)
        self.create_subscription(Odometry, '/uav/estimator/odom', self.odom_callback, CONTROL)
        self.create_subscription(TrajectorySetpoint, '/uav/setpoint', self.setpoint_callback,
                                 CONTROL)
        self.create_subscription(VehicleCommand, '/uav/command', self.command_callback, CONTROL)
        self.create_timer(0.05, self.status_callback)
        self._state: EstimatorState | None = None
        self._state_wall = -math.inf
        self._position = (0.0, 0.0, 0.0)
        self._t_prev: float | None = None
        self._last = None
        self._landed_since: float | None = None
        self._decision = None

    def _now(self) -> float:
        return self.get_clock().now().nanoseconds * 1e-9

    def _estimator_ok(self, now: float) -> bool:
        s = self._state
        return (s is not None and s.initialized and s.status in (2, 3)
                and now - self._state_wall <= self.estimator_timeout)

    def _landed(self) -> bool:
        s, last = self._state, self._last
        if s is None:
            return True
        if last is None:                   # not flying yet: on the ground
            return True
        return last.thrust < 0.7 * self.hover and abs(s.velocity_world.z) < 0.15

    def odom_callback(self, msg: Odometry) -> None:
        """Keep the estimated position (map ENU -> NED)."""
        p = msg.pose.pose.position
        self._position = tuple(enu_to_ned((p.x, p.y, p.z)))

    def setpoint_callback(self, msg: TrajectorySetpoint) -> None:
        """Validate and store a setpoint; a refusal is logged with its reason."""
        sp = Setpoint(msg.mode, msg.frame, _v(msg.position), _v(msg.velocity),
                      _v(msg.acceleration), msg.yaw_mode, msg.yaw, msg.yaw_rate)
        if not self.supervisor.setpoint(self._now(), sp):
            self.get_logger().warning(self.supervisor.message, throttle_duration_sec=1.0)

    def command_callback(self, msg: VehicleCommand) -> None:
        """ARM / DISARM / KILL."""
        now = self._now()
        ok = self.supervisor.command(now, msg.command, self._estimator_ok(now), self._landed())
        (self.get_logger().info if ok else self.get_logger().warning)(self.supervisor.message)
        if msg.command == VehicleCommand.KILL:
            self._publish_motors(msg.header.stamp, [0.0] * 4, False)
        if ok and msg.command == VehicleCommand.ARM:
            self.controller.reset()
            self._last = None

    def state_callback(self, msg: EstimatorState) -> None:
        """One control step per estimate."""
        self._state, self._state_wall = msg, self._now()
        t = msg.header.stamp.sec + msg.header.stamp.nanosec * 1e-9
        dt = 0.005 if self._t_prev is None else min(0.05, max(1e-4, t - self._t_prev))
        self._t_prev = t
        now = self._now()
        ok = self._estimator_ok(now)
        decision = self.supervisor.decide(now, ok, self._landed() and self._in_land(),
                                          self._position)
        self._decision = decision
        if not decision.armed or decision.setpoint is None:
            self._last = None
            self._publish_motors(msg.header.stamp, [0.0] * 4, False)
            return
        if decision.attitude_only:
            # no usable estimate: level, heading kept, slightly under hover (descends)
            sp_q = (1.0, 0.0, 0.0, 0.0)
            torque, _ = self.controller.attitude.update(dt, _q(msg.attitude),
                                                        _v(msg.angular_velocity), sp_q)
            motors, _ = self.controller.mixer.mix(0.9 * self.hover, torque)
            self._publish_motors(msg.header.stamp, [float(v) for v in motors], True)
            return
        out = self.controller.update(dt, decision.setpoint, _q(msg.attitude),
                                     _v(msg.angular_velocity), _v(msg.velocity_world),
                                     _v(msg.velocity_body), self._position)
        self._last = out
        self._publish_motors(msg.header.stamp, [float(v) for v in out.motor_thrust], True)
        att = AttitudeSetpoint()
        att.header.stamp = msg.header.stamp
        att.attitude = Quaternion(w=out.q_d[0], x=out.q_d[1], y=out.q_d[2], z=out.q_d[3])
        att.thrust = float(out.thrust)
        self.att_pub.publish(att)

    def _in_land(self) -> bool:
        return self._decision is not None and self._decision.mode == MODE_LAND

    def _publish_motors(self, stamp, thrust, armed: bool) -> None:
        msg = ActuatorCommand()
        msg.header.stamp = stamp
        msg.motor_thrust = thrust
        msg.armed = armed
        self.act_pub.publish(msg)

    def status_callback(self) -> None:
        """20 Hz ControllerStatus."""
        d, last = self._decision, self._last
        msg = ControllerStatus()
        msg.header.stamp = self.get_clock().now().to_msg()
        msg.armed = self.supervisor.armed
        msg.landed = self._landed()
        msg.mode = d.mode if d is not None else 0
        msg.failsafe = d.failsafe if d is not None else 0
        if last is not None:
            msg.velocity_error = Vector3(x=float(last.error_frd[0]), y=float(last.error_frd[1]),
                                         z=float(last.error_frd[2]))
            msg.integrator = Vector3(x=float(last.delta_hat[0]), y=float(last.delta_hat[1]),
                                     z=float(last.delta_hat[2]))
            msg.thrust = float(last.thrust)
            msg.saturation = int(last.saturation) & 0xFF
        msg.rejected_setpoints = self.supervisor.rejected_setpoints
        msg.message = self.supervisor.message
        self.status_pub.publish(msg)


def main(args=None) -> None:
    """Run the node until SIGINT; exit code 2 on bad parameters."""
    run_node(McAttVelControllerNode, 'mc_att_vel_controller', args,
             config_errors=(ValueError,))


if __name__ == '__main__':
    main()
