"""Test node: the ground station and vehicle sides of the radio_link wiring test.

Waits until radio_link and the listener are in the graph, then for --duration
seconds (steady-clock timers) publishes PoseStamped on /gs/mocap/pose at
--mocap-rate Hz (pose.position.x = sequence number, stamp = clock now), a
recognisable TrajectorySetpoint on /gs/setpoint at 20 Hz, a VehicleCommand ARM
on /gs/command at 2 Hz, an EstimatorState on /uav/estimator/telemetry at 50 Hz and
a ControllerStatus on /uav/control/status at 20 Hz (armed, mode AUTO_POSITION,
message = its sequence number), as the controller sends it.
Then prints one JSON line: what it published (mocap stamps per sequence number).

Usage: radio_talker.py [--duration S] [--mocap-rate HZ] [--wait-timeout S]
Exit code 0 after publishing, 3 when the graph did not come up in time.
"""

from __future__ import annotations

import argparse
import json
import sys
import time

import rclpy
from geometry_msgs.msg import PoseStamped
from rclpy.clock import Clock, ClockType
from rclpy.node import Node

from vaa_common.qos import CONTROL, SENSOR
from vaa_msgs.msg import ControllerStatus, EstimatorState, TrajectorySetpoint, VehicleCommand


class RadioTalker(Node):
    """Publishes the five input streams of radio_link at fixed steady-clock rates."""

    def __init__(self, mocap_rate: float) -> None:
        super().__init__('radio_talker')
        self.mocap_rate = mocap_rate
        self.mocap_pub = self.create_publisher(PoseStamped, '/gs/mocap/pose', SENSOR)
        self.setpoint_pub = self.create_publisher(TrajectorySetpoint, '/gs/setpoint', CONTROL)
        self.command_pub = self.create_publisher(VehicleCommand, '/gs/command', CONTROL)
        self.state_pub = self.create_publisher(EstimatorState, '/uav/estimator/telemetry',
                                               CONTROL)
        self.status_pub = self.create_publisher(ControllerStatus, '/uav/control/status', CONTROL)
        self.stamps: list[list[int]] = []
        self.counts = {'setpoint': 0, 'command': 0, 'state': 0, 'status': 0}

    def graph_ready(self) -> bool:
        """radio_link subscribes to our topics and the listener to its outputs."""
        return (self.count_subscribers('/gs/mocap/pose') >= 1
                and self.count_subscribers('/gs/setpoint') >= 1
                and self.count_subscribers('/uav/mocap/pose') >= 1
                and self.count_subscribers('/uav/setpoint') >= 1
                and self.count_subscribers('/uav/control/status') >= 1
                and self.count_subscribers('/gs/control/status') >= 1)

    def start(self) -> None:
        """Create the publishing timers on the steady clock."""
        steady = Clock(clock_type=ClockType.STEADY_TIME)
        self.create_timer(1.0 / self.mocap_rate, self.mocap_callback, clock=steady)
        self.create_timer(0.05, self.setpoint_callback, clock=steady)
        self.create_timer(0.5, self.command_callback, clock=steady)
        self.create_timer(0.02, self.state_callback, clock=steady)
        self.create_timer(0.05, self.status_callback, clock=steady)

    def mocap_callback(self) -> None:
        """Publish the next pose; its sequence number rides in position.x."""
        msg = PoseStamped()
        msg.header.stamp = self.get_clock().now().to_msg()
        msg.header.frame_id = 'map'
        msg.pose.position.x = float(len(self.stamps))
        msg.pose.orientation.w = 1.0
        self.stamps.append([len(self.stamps), msg.header.stamp.sec, msg.header.stamp.nanosec])
        self.mocap_pub.publish(msg)

    def setpoint_callback(self) -> None:
        """Publish a velocity setpoint with recognisable values."""
        msg = TrajectorySetpoint()
        msg.header.stamp = self.get_clock().now().to_msg()
        msg.header.frame_id = 'ned'
        msg.mode = TrajectorySetpoint.MODE_VELOCITY
        msg.frame = TrajectorySetpoint.FRAME_HEADING
        msg.velocity.x, msg.velocity.y, msg.velocity.z = 1.5, -0.25, 0.125
        msg.yaw_mode = TrajectorySetpoint.YAW_RATE
        msg.yaw_rate = 0.3
        self.counts['setpoint'] += 1
        self.setpoint_pub.publish(msg)

    def command_callback(self) -> None:
        """Publish an ARM command."""
        msg = VehicleCommand(command=VehicleCommand.ARM, source='radio_wiring_test')
        msg.header.stamp = self.get_clock().now().to_msg()
        self.counts['command'] += 1
        self.command_pub.publish(msg)

    def state_callback(self) -> None:
        """Publish an estimator state (the telemetry the link caps at 10 Hz)."""
        msg = EstimatorState()
        msg.header.stamp = self.get_clock().now().to_msg()
        msg.initialized = True
        msg.aiding_resets = self.counts['state']
        self.counts['state'] += 1
        self.state_pub.publish(msg)

    def status_callback(self) -> None:
        """Publish a controller status (20 Hz, the link caps it at 10 Hz)."""
        msg = ControllerStatus(mode=ControllerStatus.MODE_AUTO_POSITION, armed=True,
                               message=str(self.counts['status']))
        msg.header.stamp = self.get_clock().now().to_msg()
        self.counts['status'] += 1
        self.status_pub.publish(msg)


def main() -> int:
    """Wait for the graph, publish for the duration, print JSON, exit."""
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument('--duration', type=float, default=6.0)
    parser.add_argument('--mocap-rate', type=float, default=100.0)
    parser.add_argument('--wait-timeout', type=float, default=15.0)
    args = parser.parse_args()
    rclpy.init()
    node = RadioTalker(args.mocap_rate)
    deadline = time.monotonic() + args.wait_timeout
    while not node.graph_ready():
        if time.monotonic() > deadline:
            print('radio_talker: radio_link or the listener never appeared', file=sys.stderr)
            node.destroy_node()
            rclpy.try_shutdown()
            return 3
        rclpy.spin_once(node, timeout_sec=0.05)
    time.sleep(0.5)  # let the matched endpoints finish their handshakes
    node.start()
    end = time.monotonic() + args.duration
    while time.monotonic() < end:
        rclpy.spin_once(node, timeout_sec=0.01)
    node.destroy_node()
    rclpy.try_shutdown()
    print(json.dumps({'mocap_stamps': node.stamps, **node.counts}), flush=True)
    return 0


if __name__ == '__main__':
    sys.exit(main())
