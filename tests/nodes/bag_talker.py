"""Test node: publishes a known, numbered multi-topic stream for the bag tool tests.

Topics (QoS as in the graph):
  /uav/imu               sensor_msgs/Imu            200 Hz, SENSOR (best effort)
  /gs/mocap/pose         geometry_msgs/PoseStamped  100 Hz, SENSOR
  /uav/estimator/state   vaa_msgs/EstimatorState     50 Hz, CONTROL (reliable)
  /gs/fsm/state          vaa_msgs/FsmState           once at start, LATCHED (transient local)
Message k of a topic carries k: Imu angular_velocity.x, PoseStamped
pose.position.x, EstimatorState aiding_resets. Parameters: ``count`` (IMU
messages; 0 = publish until stopped; the other topics publish count/2 and
count/4), ``wait_for`` (subscriptions every publisher needs before the stream
starts). Prints ``started`` and, after the last message, ``done <imu> <mocap>
<state>``, then stays up until SIGINT.
"""

from __future__ import annotations

import sys
import time

import rclpy
from geometry_msgs.msg import PoseStamped
from rclpy.executors import ExternalShutdownException
from rclpy.node import Node
from sensor_msgs.msg import Imu

from vaa_common.qos import CONTROL, LATCHED, SENSOR
from vaa_msgs.msg import EstimatorState, FsmState


class BagTalker(Node):
    """Publishes the numbered stream described in the module docstring."""

    def __init__(self) -> None:
        super().__init__('bag_talker')
        self.count = int(self.declare_parameter('count', 600).value)
        self.wait_for = int(self.declare_parameter('wait_for', 1).value)
        self.imu_pub = self.create_publisher(Imu, '/uav/imu', SENSOR)
        self.pose_pub = self.create_publisher(PoseStamped, '/gs/mocap/pose', SENSOR)
        self.state_pub = self.create_publisher(EstimatorState, '/uav/estimator/state', CONTROL)
        self.fsm_pub = self.create_publisher(FsmState, '/gs/fsm/state', LATCHED)
        self.fsm_pub.publish(FsmState(state=7, name='figure_eight', accepted_from='bag_test'))
        self.k = 0
        self.sent = [0, 0, 0]
        self.started = False
        self.done = False
        self.timer = self.create_timer(0.005, self.tick)

    def ready(self) -> bool:
        """Whether every publisher has its subscribers."""
        return all(p.get_subscription_count() >= self.wait_for
                   for p in (self.imu_pub, self.pose_pub, self.state_pub, self.fsm_pub))

    def tick(self) -> None:
        """One 200 Hz step: IMU always, mocap every 2nd, estimator every 4th."""
        if self.done:
            return
        if not self.started:
            if not self.ready():
                return
            self.started = True
            print('started', flush=True)
            time.sleep(0.2)  # let the matched readers finish their handshake
        stamp = self.get_clock().now().to_msg()
        imu = Imu()
        imu.header.stamp = stamp
        imu.header.frame_id = 'base_link'
        imu.angular_velocity.x = float(self.sent[0])
        imu.linear_acceleration.z = 9.80665
        imu.orientation_covariance[0] = -1.0
        self.imu_pub.publish(imu)
        self.sent[0] += 1
        if self.k % 2 == 0:
            pose = PoseStamped()
            pose.header.stamp = stamp
            pose.header.frame_id = 'map'
            pose.pose.position.x = float(self.sent[1])
            pose.pose.orientation.w = 1.0
            self.pose_pub.publish(pose)
            self.sent[1] += 1
        if self.k % 4 == 0:
            state = EstimatorState()
            state.header.stamp = stamp
            state.header.frame_id = 'ned'
            state.initialized = True
            state.aiding_resets = self.sent[2]
            state.drag_coefficient = 0.25
            self.state_pub.publish(state)
            self.sent[2] += 1
        self.k += 1
        if self.count and self.sent[0] >= self.count:
            self.done = True
            print('done', *self.sent, flush=True)


def main(args=None) -> None:
    """Run the talker until SIGINT."""
    rclpy.init(args=args)
    node = BagTalker()
    try:
        rclpy.spin(node)
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    finally:
        node.destroy_node()
        rclpy.try_shutdown()
        sys.stdout.flush()


if __name__ == '__main__':
    main()
