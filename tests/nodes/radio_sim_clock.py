"""Test node: drives radio_link on simulated time and records what it delivers.

Waits until radio_link subscribes to /clock and /gs/mocap/pose, then publishes
/clock from 100 s in 1 ms steps at --speed times real time for --duration
simulated seconds, and a PoseStamped stamped with the simulated time on
/gs/mocap/pose every 10 ms of simulated time. Records the stamps of the poses
on /uav/mocap/pose and the /gs/link/status messages; prints one JSON line.

Usage: radio_sim_clock.py [--duration S] [--speed X] [--wait-timeout S]
Exit code 0 after the run, 3 when radio_link never appeared.
"""

from __future__ import annotations

import argparse
import json
import sys
import time

import rclpy
from builtin_interfaces.msg import Time
from geometry_msgs.msg import PoseStamped
from rclpy.node import Node
from rosgraph_msgs.msg import Clock

from vaa_common.qos import CONTROL, SENSOR
from vaa_msgs.msg import LinkStatus

START_NS = 100_000_000_000
STEP_NS = 1_000_000
POSE_EVERY = 10  # clock steps


def to_time(ns: int) -> Time:
    """Nanoseconds -> builtin_interfaces/Time."""
    return Time(sec=ns // 1_000_000_000, nanosec=ns % 1_000_000_000)


def seconds(stamp: Time) -> float:
    """builtin_interfaces/Time -> seconds."""
    return stamp.sec + stamp.nanosec * 1e-9


def main() -> int:
    """Wait for radio_link, run the simulated clock, print JSON, exit."""
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument('--duration', type=float, default=4.0)
    parser.add_argument('--speed', type=float, default=2.0)
    parser.add_argument('--wait-timeout', type=float, default=15.0)
    args = parser.parse_args()
    rclpy.init()
    node = Node('radio_sim_clock')
    clock_pub = node.create_publisher(Clock, '/clock', 10)
    pose_pub = node.create_publisher(PoseStamped, '/gs/mocap/pose', SENSOR)
    received: list[float] = []
    statuses: list[dict] = []
    node.create_subscription(PoseStamped, '/uav/mocap/pose',
                             lambda m: received.append(seconds(m.header.stamp)), SENSOR)
    node.create_subscription(
        LinkStatus, '/gs/link/status',
        lambda m: statuses.append({'stamp': seconds(m.header.stamp), 'link_up': m.link_up,
                                   'dropped_link_down': m.dropped_link_down,
                                   'mocap_rate': m.mocap_rate}), CONTROL)
    deadline = time.monotonic() + args.wait_timeout
    while (node.count_subscribers('/clock') < 1 or node.count_subscribers('/gs/mocap/pose') < 1
           or node.count_publishers('/uav/mocap/pose') < 1):
        if time.monotonic() > deadline:
            print('radio_sim_clock: radio_link never appeared', file=sys.stderr)
            node.destroy_node()
            rclpy.try_shutdown()
            return 3
        rclpy.spin_once(node, timeout_sec=0.05)
    time.sleep(0.5)  # let the matched endpoints finish their handshakes
    wall0 = time.monotonic()
    steps = round(args.duration * 1e9 / STEP_NS)
    for k in range(1, steps + 1):
        now_ns = START_NS + k * STEP_NS
        clock_pub.publish(Clock(clock=to_time(now_ns)))
        if k % POSE_EVERY == 0:
            pose = PoseStamped()
            pose.header.stamp = to_time(now_ns)
            pose.header.frame_id = 'map'
            pose.pose.orientation.w = 1.0
            pose_pub.publish(pose)
        target = wall0 + k * STEP_NS * 1e-9 / args.speed
        while (left := target - time.monotonic()) > 0:
            rclpy.spin_once(node, timeout_sec=left)
    end = time.monotonic() + 0.3
    while time.monotonic() < end:
        rclpy.spin_once(node, timeout_sec=0.05)
    node.destroy_node()
    rclpy.try_shutdown()
    print(json.dumps({'received': received, 'statuses': statuses,
                      'wall_s': time.monotonic() - wall0}), flush=True)
    return 0


if __name__ == '__main__':
    sys.exit(main())
