"""Test node: feeds mc_quat_pos_control GPS velocities, good and bad, and records what comes out.

Usage: mocap_gps_talker.py [--count N] [--timeout S]
Waits until mc_quat_pos_control subscribes /uav/gps/velocity and publishes
/uav/velocity/measured, then publishes N geometry_msgs/TwistStamped (map
ENU, SENSOR) at 10 Hz stamped 1000 s + k * 0.1 s: ENU (1.0, 2.0, 0.5) m/s,
except every k % 5 == 3 (NaN east) and k % 7 == 5 (6 m/s east, faster than
max_speed). Prints one JSON line: what it sent (stamp ns, kind) and every
measurement it received. Exit code 1 if the node never showed up.
"""

from __future__ import annotations

import argparse
import json
import math
import sys
import threading
import time

import rclpy
from geometry_msgs.msg import TwistStamped
from rclpy.executors import ExternalShutdownException, SingleThreadedExecutor
from rclpy.node import Node

from vaa_common.qos import CONTROL, SENSOR
from vaa_msgs.msg import VelocityMeasurement

BASE_S = 1000
PERIOD_NS = 100_000_000


def kind_of(k: int) -> str:
    if k % 5 == 3:
        return 'nan'
    if k % 7 == 5:
        return 'fast'
    return 'good'


def main() -> None:
    """Publish, record, print JSON, exit."""
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument('--count', type=int, default=30)
    parser.add_argument('--timeout', type=float, default=10.0)
    args = parser.parse_args()
    rclpy.init()
    node = Node('mocap_gps_talker')
    received: list[dict] = []
    lock = threading.Lock()

    def measurement_callback(msg: VelocityMeasurement) -> None:
        v = msg.velocity_world
        with lock:
            received.append({
                'stamp_ns': msg.header.stamp.sec * 10**9 + msg.header.stamp.nanosec,
                'frame_id': msg.header.frame_id, 'source': msg.source,
                'velocity': [v.x, v.y, v.z], 'world_valid': msg.world_valid,
                'body_valid': msg.body_valid, 'position_valid': msg.position_valid,
                'attitude_valid': msg.attitude_valid, 'velocity_std': msg.velocity_std,
                'rejected': msg.rejected_samples})

    pub = node.create_publisher(TwistStamped, '/uav/gps/velocity', SENSOR)
    node.create_subscription(VelocityMeasurement, '/uav/velocity/measured',
                             measurement_callback, CONTROL)
    executor = SingleThreadedExecutor()
    executor.add_node(node)

    def spin() -> None:
        try:
            executor.spin()
        except ExternalShutdownException:
            pass

    thread = threading.Thread(target=spin, daemon=True)
    thread.start()
    deadline = time.monotonic() + args.timeout
    while (pub.get_subscription_count() == 0
           or node.count_publishers('/uav/velocity/measured') == 0):
        if time.monotonic() > deadline:
            print('mc_quat_pos_control did not show up', file=sys.stderr)
            rclpy.try_shutdown()
            sys.exit(1)
        time.sleep(0.05)
    time.sleep(0.5)  # let the matching settle on both topics
    sent = []
    for k in range(args.count):
        msg = TwistStamped()
        msg.header.stamp.sec = BASE_S + k // 10
        msg.header.stamp.nanosec = (k % 10) * PERIOD_NS
        msg.header.frame_id = 'map'
        kind = kind_of(k)
        msg.twist.linear.x = math.nan if kind == 'nan' else (6.0 if kind == 'fast' else 1.0)
        msg.twist.linear.y, msg.twist.linear.z = 2.0, 0.5
        if kind == 'fast':
            msg.twist.linear.y = 0.0
        pub.publish(msg)
        sent.append({'stamp_ns': BASE_S * 10**9 + k * PERIOD_NS, 'kind': kind})
        time.sleep(0.1)
    time.sleep(0.5)
    with lock:
        print(json.dumps({'sent': sent, 'received': received}), flush=True)
    rclpy.try_shutdown()
    thread.join(timeout=5.0)
    node.destroy_node()


if __name__ == '__main__':
    main()
