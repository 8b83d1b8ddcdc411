"""Test node: publishes /clock and counts who subscribes to it.

Publishes /clock from 100 s in 10 ms steps at real time for --duration
seconds (after --wait seconds for subscribers to appear, at most), and prints
one JSON line: the largest number of /clock subscriptions it saw while
publishing and the last time it published.

Usage: sim_clock.py [--duration S] [--wait S] [--subscribers N]
"""

from __future__ import annotations

import argparse
import json
import time

import rclpy
from builtin_interfaces.msg import Time
from rclpy.node import Node
from rosgraph_msgs.msg import Clock

START_NS = 100_000_000_000
STEP_NS = 10_000_000


def main() -> int:
    """Wait for subscribers, publish the clock, print JSON."""
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument('--duration', type=float, default=2.0)
    parser.add_argument('--wait', type=float, default=20.0)
    parser.add_argument('--subscribers', type=int, default=1,
                        help='start once this many /clock subscriptions are seen')
    args = parser.parse_args()
    rclpy.init()
    node = Node('sim_clock')
    pub = node.create_publisher(Clock, '/clock', 10)
    deadline = time.monotonic() + args.wait
    while node.count_subscribers('/clock') < args.subscribers and time.monotonic() < deadline:
        time.sleep(0.05)
    time.sleep(1.0)    # late joiners: a second subscription would show up now
    most = 0
    now_ns = START_NS
    for _ in range(round(args.duration * 1e9 / STEP_NS)):
        now_ns += STEP_NS
        pub.publish(Clock(clock=Time(sec=now_ns // 1_000_000_000,
                                     nanosec=now_ns % 1_000_000_000)))
        most = max(most, node.count_subscribers('/clock'))
        time.sleep(STEP_NS * 1e-9)
    print(json.dumps({'subscribers': most, 'last': now_ns * 1e-9}), flush=True)
    node.destroy_node()
    rclpy.try_shutdown()
    return 0


if __name__ == '__main__':
    raise SystemExit(main())
