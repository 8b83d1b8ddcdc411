"""Publishes an EstimatorState (velocity_world.x = a counter) and a TrajectorySetpoint at
50 Hz; prints one JSON line of their subscriber counts every 0.25 s."""

from __future__ import annotations

import json
import math
import sys

import rclpy
from rclpy.node import Node

from vaa_common.qos import CONTROL
from vaa_msgs.msg import EstimatorState, TrajectorySetpoint


def main() -> None:
    rclpy.init()
    node = Node('foxglove_talker')
    state_pub = node.create_publisher(EstimatorState, '/uav/estimator/state', CONTROL)
    sp_pub = node.create_publisher(TrajectorySetpoint, '/uav/setpoint', CONTROL)
    count = [0]

    def publish() -> None:
        count[0] += 1
        state = EstimatorState()
        state.header.stamp = node.get_clock().now().to_msg()
        state.velocity_world.x = float(count[0])
        state_pub.publish(state)
        sp = TrajectorySetpoint(mode=TrajectorySetpoint.MODE_POSITION, yaw_mode=1,
                                yaw=math.pi / 2)
        sp.header.stamp = state.header.stamp
        sp.position.x, sp.position.y, sp.position.z = 1.0, 2.0, -3.0
        sp_pub.publish(sp)
        if count[0] % 12 == 0:
            print(json.dumps({'state_subs': state_pub.get_subscription_count(),
                              'setpoint_subs': sp_pub.get_subscription_count()}), flush=True)

    node.create_timer(0.02, publish)
    try:
        rclpy.spin(node)
    except KeyboardInterrupt:
        pass
    finally:
        node.destroy_node()
        rclpy.try_shutdown()
    sys.exit(0)


if __name__ == '__main__':
    main()
