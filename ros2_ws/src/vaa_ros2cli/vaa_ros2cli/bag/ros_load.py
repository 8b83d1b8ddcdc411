"""Publisher process of ``vaa bench bag``: one of the :mod:`load_profiles` loads, on schedule.

``python -m vaa_ros2cli.bag.ros_load --profile graph --duration 10``
waits until every publisher has a subscription, publishes each stream at its
rate (pre-serialized messages of the real types, so real sizes; the stamp of
a header is not updated, which does not change the size), then waits for the
reliable subscribers' acknowledgements and prints one JSON line:
``{"published": {topic: count}, "seconds": s, "max_late_ms": ms}``.
"""

from __future__ import annotations

import argparse
import heapq
import json
import sys
import time

import rclpy
from rclpy.duration import Duration
from rclpy.node import Node
from rclpy.serialization import serialize_message

from vaa_common.qos import CONTROL, LATCHED, SENSOR
from vaa_common.ros_cdr import message_class
from vaa_common.ros_node import teardown_watchdog
from vaa_ros2cli.bag.load_profiles import PROFILES

_QOS = {'sensor': SENSOR, 'control': CONTROL, 'latched': LATCHED}


def sample(type_name: str) -> bytes:
    """A serialized message of the type with plausible frame ids (default-valued otherwise)."""
    msg = message_class(type_name)()
    if hasattr(msg, 'header'):
        msg.header.frame_id = 'base_link' if 'Imu' in type_name else 'map'
    if hasattr(msg, 'child_frame_id'):
        msg.child_frame_id = 'base_link'
    if hasattr(msg, 'name') and isinstance(msg.name, str):
        msg.name = 'hover'
    return serialize_message(msg)


def main(argv: list[str] | None = None) -> int:
    """Publish the load; print the JSON report."""
    parser = argparse.ArgumentParser(prog='python -m vaa_ros2cli.bag.ros_load',
                                     description=__doc__.split('\n\n')[0])
    parser.add_argument('--profile', choices=sorted(PROFILES), required=True)
    parser.add_argument('--duration', type=float, default=10.0, help='seconds of publishing')
    parser.add_argument('--wait', type=float, default=30.0,
                        help='give up after this long without subscriptions [s]')
    args = parser.parse_args(argv)
    rclpy.init()
    node = Node('bag_bench_load')
    streams = PROFILES[args.profile]
    pubs = [node.create_publisher(message_class(s.type_name), s.topic, _QOS[s.qos])
            for s in streams]
    data = [sample(s.type_name) for s in streams]
    deadline = time.monotonic() + args.wait
    while any(p.get_subscription_count() < 1 for p in pubs):
        if time.monotonic() > deadline:
            print('ros_load: no subscription on some topics', file=sys.stderr)
            return 1
        time.sleep(0.01)
    time.sleep(0.5)
    counts = [0] * len(streams)
    start = time.monotonic()
    end = start + args.duration
    due = [(start, i) for i in range(len(streams))]
    heapq.heapify(due)
    max_late = 0.0
    while due:
        t, i = due[0]
        now = time.monotonic()
        if t > now:
            time.sleep(min(t - now, 0.001))
            continue
        heapq.heappop(due)
        max_late = max(max_late, now - t)
        pubs[i].publish(data[i])
        counts[i] += 1
        following = start + counts[i] / streams[i].rate
        if following < end:
            heapq.heappush(due, (following, i))
    seconds = time.monotonic() - start
    for pub, stream in zip(pubs, streams, strict=True):
        if stream.qos != 'sensor':
            pub.wait_for_all_acked(Duration(seconds=2))
    time.sleep(0.5)
    print(json.dumps({'published': {s.topic: n for s, n in zip(streams, counts, strict=True)},
                      'seconds': seconds, 'max_late_ms': max_late * 1e3}), flush=True)
    with teardown_watchdog():
        node.destroy_node()
        rclpy.try_shutdown()
    return 0


if __name__ == '__main__':
    sys.exit(main())
