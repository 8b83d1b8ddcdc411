"""Test node for the ``ros2`` command tests: parameters, a subscriber and an optional publisher.

Node ``ros2_cli_probe`` declares parameters of every scalar type (``gain`` is a double
limited to [0, 10]), prints each vaa_msgs/FsmCommand received on /gs/fsm/command as one
JSON line on stdout, and with ``-p imu_rate:=R`` publishes sensor_msgs/Imu on /probe/imu
at R Hz (sensor-data QoS, like /uav/imu).
"""

from __future__ import annotations

import json

import rclpy
from rcl_interfaces.msg import FloatingPointRange, ParameterDescriptor
from rclpy.executors import ExternalShutdownException
from rclpy.node import Node
from sensor_msgs.msg import Imu

from vaa_common.qos import CONTROL, SENSOR
from vaa_msgs.msg import FsmCommand


class Ros2CliProbe(Node):
    """Parameters to get/set, a command subscriber, an IMU-like publisher."""

    def __init__(self) -> None:
        super().__init__('ros2_cli_probe')
        self.declare_parameter('gain', 1.5, ParameterDescriptor(
            description='a bounded double',
            floating_point_range=[FloatingPointRange(from_value=0.0, to_value=10.0)]))
        self.declare_parameter('count', 3)
        self.declare_parameter('label', 'x')
        self.declare_parameter('enabled', True)
        self.declare_parameter('weights', [1.0, 2.0])
        rate = float(self.declare_parameter('imu_rate', 0.0).value)
        self.create_subscription(FsmCommand, '/gs/fsm/command', self.on_command, CONTROL)
        self.imu_pub = self.create_publisher(Imu, '/probe/imu', SENSOR)
        if rate > 0.0:
            self.create_timer(1.0 / rate, self.publish_imu)
        print(json.dumps({'ready': True}), flush=True)

    def on_command(self, msg: FsmCommand) -> None:
        print(json.dumps({'state': msg.state, 'source': msg.source}), flush=True)

    def publish_imu(self) -> None:
        msg = Imu()
        msg.header.stamp = self.get_clock().now().to_msg()
        msg.linear_acceleration.z = 9.81
        self.imu_pub.publish(msg)


def main() -> None:
    rclpy.init()
    node = Ros2CliProbe()
    try:
        rclpy.spin(node)
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    finally:
        node.destroy_node()
        rclpy.try_shutdown()


if __name__ == '__main__':
    main()
