"""Test node: records what radio_link delivers, prints it as one JSON line (wiring test).

Subscribes to /uav/mocap/pose, /uav/setpoint, /uav/command, /gs/estimator/state,
/gs/control/status and /gs/link/status. Records the steady-clock receive time (s),
sequence number (pose.position.x), header stamp and ROS-clock receive time (ns) of
every pose, receive times of the estimator states, receive time, sequence number
(message), armed and mode of every controller status, every link status with its
receive time, and the last setpoint and command. Exits once
poses have arrived and then none for --quiet seconds, or after --timeout.

Usage: radio_listener.py [--quiet S] [--timeout S]
Exit code 0 when poses arrived, 3 when none did.
"""

from __future__ import annotations

import argparse
import json
import sys
import time

import rclpy
from geometry_msgs.msg import PoseStamped
from rclpy.node import Node

from vaa_common.qos import CONTROL, SENSOR
from vaa_msgs.msg import (
    ControllerStatus,
    EstimatorState,
    LinkStatus,
    TrajectorySetpoint,
    VehicleCommand,
)


class RadioListener(Node):
    """Collects the radio_link outputs into plain records."""

    def __init__(self) -> None:
        super().__init__('radio_listener')
        self.mocap: list[list[float]] = []
        self.state_times: list[float] = []
        self.control_status: list[list] = []
        self.statuses: list[dict] = []
        self.last: dict[str, dict] = {}
        self.setpoint_count = 0
        self.create_subscription(PoseStamped, '/uav/mocap/pose', self.mocap_callback, SENSOR)
        self.create_subscription(TrajectorySetpoint, '/uav/setpoint', self.setpoint_callback,
                                 CONTROL)
        self.create_subscription(VehicleCommand, '/uav/command', self.command_callback, CONTROL)
        self.create_subscription(EstimatorState, '/gs/estimator/state',
                                 lambda _: self.state_times.append(time.monotonic()), CONTROL)
        self.create_subscription(ControllerStatus, '/gs/control/status',
                                 self.control_status_callback, CONTROL)
        self.create_subscription(LinkStatus, '/gs/link/status', self.status_callback, CONTROL)

    def mocap_callback(self, msg: PoseStamped) -> None:
        """Record receive time, sequence number and stamp."""
        self.mocap.append([time.monotonic(), msg.pose.position.x,
                           msg.header.stamp.sec, msg.header.stamp.nanosec,
                           self.get_clock().now().nanoseconds])

    def setpoint_callback(self, msg: TrajectorySetpoint) -> None:
        """Keep the content of the last setpoint."""
        self.setpoint_count += 1
        self.last['setpoint'] = {
            'frame_id': msg.header.frame_id, 'mode': msg.mode, 'frame': msg.frame,
            'velocity': [msg.velocity.x, msg.velocity.y, msg.velocity.z],
            'yaw_mode': msg.yaw_mode, 'yaw_rate': msg.yaw_rate, 'count': self.setpoint_count,
        }

    def command_callback(self, msg: VehicleCommand) -> None:
        """Keep the last command."""
        self.last['command'] = {'command': msg.command, 'source': msg.source}

    def control_status_callback(self, msg: ControllerStatus) -> None:
        """Record receive time, sequence number, armed and mode of a controller status."""
        self.control_status.append([time.monotonic(), int(msg.message), msg.armed, msg.mode])

    def status_callback(self, msg: LinkStatus) -> None:
        """Record a link status with its receive time."""
        self.statuses.append({
            'time': time.monotonic(), 'link_up': msg.link_up, 'forwarded': msg.forwarded,
            'dropped_rate_cap': msg.dropped_rate_cap, 'dropped_loss': msg.dropped_loss,
            'dropped_link_down': msg.dropped_link_down,
            'mean_latency': msg.mean_latency, 'mocap_rate': msg.mocap_rate,
        })


def main() -> int:
    """Listen until the poses stop, print JSON, exit."""
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument('--quiet', type=float, default=1.0)
    parser.add_argument('--timeout', type=float, default=30.0)
    args = parser.parse_args()
    rclpy.init()
    node = RadioListener()
    deadline = time.monotonic() + args.timeout
    while time.monotonic() < deadline:
        rclpy.spin_once(node, timeout_sec=0.05)
        if node.mocap and time.monotonic() - node.mocap[-1][0] > args.quiet:
            break
    node.destroy_node()
    rclpy.try_shutdown()
    print(json.dumps({'mocap': node.mocap, 'state_times': node.state_times,
                      'control_status': node.control_status,
                      'statuses': node.statuses, **node.last}), flush=True)
    return 0 if node.mocap else 3


if __name__ == '__main__':
    sys.exit(main())
