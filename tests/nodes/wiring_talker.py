"""Test node: publishes known vaa_msgs messages until stopped (wiring tests).

Publishes a vaa_msgs/EstimatorState with recognisable values at 20 Hz on
/uav/estimator/state (CONTROL QoS) and, once at start, a vaa_msgs/FsmState on
/gs/fsm/state with transient-local durability (LATCHED QoS).
"""

from __future__ import annotations

import rclpy
from rclpy.executors import ExternalShutdownException
from rclpy.node import Node

from vaa_common.conversions import np_to_quaternion, np_to_vector3
from vaa_common.qos import CONTROL, LATCHED
from vaa_msgs.msg import EstimatorState, FsmState


class WiringTalker(Node):
    """Publishes a fixed EstimatorState stream and one latched FsmState."""

    def __init__(self) -> None:
        super().__init__('wiring_talker')
        self.seq = 0
        self.state_pub = self.create_publisher(EstimatorState, '/uav/estimator/state', CONTROL)
        self.fsm_pub = self.create_publisher(FsmState, '/gs/fsm/state', LATCHED)
        self.fsm_pub.publish(FsmState(state=7, name='figure_eight', accepted_from='wiring_test'))
        self.timer = self.create_timer(0.05, self.timer_callback)

    def timer_callback(self) -> None:
        """Publish the next EstimatorState; aiding_resets carries a sequence number."""
        msg = EstimatorState()
        msg.header.stamp = self.get_clock().now().to_msg()
        msg.header.frame_id = 'ned'
        msg.status = EstimatorState.STATUS_OK
        msg.initialized = True
        msg.inertial_aiding = True
        msg.attitude = np_to_quaternion([0.5, 0.5, 0.5, 0.5])
        msg.velocity_world = np_to_vector3([1.25, -0.5, 0.125])
        msg.drag_coefficient = 0.2
        msg.aiding_resets = self.seq
        self.seq += 1
        self.state_pub.publish(msg)


def main(args=None) -> None:
    """Run the talker until SIGINT."""
    rclpy.init(args=args)
    node = WiringTalker()
    try:
        rclpy.spin(node)
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    finally:
        node.destroy_node()
        rclpy.try_shutdown()


if __name__ == '__main__':
    main()
