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
late or, for ``estimator_timeout``, after the estimator died (the rules:
:mod:`vaa_controller.control_loop`). Subscribes
/uav/estimator/state (raw, conversions; its position_world is the position), /uav/imu
(FLU), /uav/setpoint, /uav/command, /uav/rc; publishes /uav/actuators (per-motor
thrust, N, at the estimator rate), /uav/control/attitude_setpoint (while
subscribed) and
/uav/control/status (20 Hz). Parameters: vaa_controller.params (units,
ranges) and config/mc_att_vel_controller.yaml; read once at start.
Touchdown: in LAND, a commanded thrust below 70 % of hover with
|v_z| < 0.15 m/s counts as on the ground (:mod:`vaa_controller.touchdown`).
"""

from __future__ import annotations

import dataclasses

from rclpy.node import Node
from sensor_msgs.msg import Imu

from vaa_common.frames import flu_to_frd
from vaa_common.qos import CONTROL, SENSOR
from vaa_common.ros_local import CachedCount, LocalPublisher, create_local_subscription
from vaa_common.ros_node import run_node
from vaa_common.ros_params import declare
from vaa_common.ros_raw import ImuDecoder
from vaa_controller.control_loop import MOTORS_OFF, ControlLoop, MotorCommand
from vaa_controller.conversions import (
    CommandEncoder,
    RcDecoder,
    StateDecoder,
    setpoint_from_msg,
    stamp_ns_from_msg,
    status_msg,
)
from vaa_controller.params import RANGES, ControllerParams
from vaa_msgs.msg import (
    ActuatorCommand,
    AttitudeSetpoint,
    ControllerStatus,
    EstimatorState,
    RcInput,
    TrajectorySetpoint,
    VehicleCommand,
)

VELOCITY_LAW_TEXT = "velocity law: 'paper' (Sec. 4) or 'pid'"


class McAttVelControllerNode(Node):
    """Thin wrapper around :class:`vaa_controller.control_loop.ControlLoop`."""

    def __init__(self, **node_options) -> None:
        """Declare parameters, build the cores, create the topics."""
        super().__init__('mc_att_vel_controller', **node_options)
        values = {}
        for f in dataclasses.fields(ControllerParams):
            low, high, text = RANGES.get(f.name, (None, None, VELOCITY_LAW_TEXT))
            values[f.name] = declare(self, f.name, f.default, text, low, high)
        params = ControllerParams(**values)
        self.loop = ControlLoop(params)                  # ValueError: exit 2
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
        # The 200 Hz streams and the RC come raw and are decoded by conversions (no rclpy
        # message objects); in a process group with the estimator the estimate comes by a
        # direct call.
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
        self.create_timer(0.05, self.status_callback)

    def _now(self) -> float:
        return self.get_clock().now().nanoseconds * 1e-9

    def imu_callback(self, data: bytes) -> None:
        """Dead-reckon on the raw IMU; fly the attitude-only landing while the estimate is bad.

        The dead reckoning runs on every sample, so it is current when it takes over.
        """
        imu = self._decode_imu(data)
        self._send(self.loop.on_imu(imu.stamp_ns, imu.t, flu_to_frd(imu.gyro_flu),
                                    flu_to_frd(imu.accel_flu), self._now()))

    def state_callback(self, data: bytes) -> None:
        """One control step per estimate (a bad estimate leaves the step to the IMU path)."""
        self._send(self.loop.on_estimate(self._decode_state(data), self._now()))

    def setpoint_callback(self, msg: TrajectorySetpoint) -> None:
        """Validate and store a setpoint; a refusal is logged with its reason."""
        if not self.loop.on_setpoint(self._now(), setpoint_from_msg(msg)):
            self.get_logger().warning(self.loop.supervisor.message, throttle_duration_sec=1.0)

    def rc_callback(self, data: bytes) -> None:
        """Keep the latest RC sample (manual mode, arming throttle check)."""
        channels, valid = self._decode_rc(data)
        self.loop.on_rc(self._now(), channels, valid)

    def command_callback(self, msg: VehicleCommand) -> None:
        """ARM / DISARM / KILL (KILL: motors off at once, stamped with the command)."""
        ok = self.loop.on_command(self._now(), msg.command)
        if ok:      # two call sites: rclpy refuses two severities from one
            self.get_logger().info(self.loop.supervisor.message)
        else:
            self.get_logger().warning(self.loop.supervisor.message)
        if msg.command == VehicleCommand.KILL:
            self._send(MotorCommand(stamp_ns_from_msg(msg.header.stamp), MOTORS_OFF, False))

    def _send(self, command: MotorCommand | None) -> None:
        """Log the loop's notices; publish its motor command (and attitude setpoint, if heard)."""
        for warning, text in self.loop.notices:
            if warning:
                self.get_logger().warning(text)
            else:
                self.get_logger().info(text)
        self.loop.notices.clear()
        if command is None:
            return
        self.act_pub.publish(self._encode.actuators(command.stamp_ns, command.motor_thrust_n,
                                                    command.armed))
        out = command.control
        if out is not None and self._att_heard.get():      # observability only: when heard
            self.att_pub.publish(self._encode.attitude(command.stamp_ns, out.q_d, out.thrust))

    def status_callback(self) -> None:
        """20 Hz ControllerStatus."""
        msg = status_msg(self.loop.status())
        msg.header.stamp = self.get_clock().now().to_msg()
        self.status_pub.publish(msg)


NODE_CLASS = McAttVelControllerNode  # the class a process group (vaa_launch.ros_container) builds


def main(args=None) -> None:
    """Run the node until SIGINT; exit code 2 on bad parameters."""
    run_node(McAttVelControllerNode, 'mc_att_vel_controller', args,
             config_errors=(ValueError,))


if __name__ == '__main__':
    main()
