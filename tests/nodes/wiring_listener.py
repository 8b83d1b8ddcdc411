"""Test node: prints what it receives as one JSON line, then exits (wiring tests).

Usage: wiring_listener.py {estimator|fsm} [--count N] [--timeout S]
Exit code 0 when N messages arrived, 3 on timeout.
"""

from __future__ import annotations

import argparse
import json
import sys
import time

import rclpy
from rclpy.node import Node

from vaa_common.qos import CONTROL, LATCHED
from vaa_msgs.msg import EstimatorState, FsmState


def estimator_record(msg: EstimatorState) -> dict:
    """The fields the wiring test checks."""
    return {
        'frame_id': msg.header.frame_id, 'status': msg.status, 'initialized': msg.initialized,
        'attitude_wxyz': [msg.attitude.w, msg.attitude.x, msg.attitude.y, msg.attitude.z],
        'velocity_world': [msg.velocity_world.x, msg.velocity_world.y, msg.velocity_world.z],
        'drag_coefficient': msg.drag_coefficient, 'seq': msg.aiding_resets,
    }


def fsm_record(msg: FsmState) -> dict:
    """The fields the wiring test checks."""
    return {'state': msg.state, 'name': msg.name, 'accepted_from': msg.accepted_from}


def main() -> int:
    """Subscribe, collect, print JSON, exit."""
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument('which', choices=['estimator', 'fsm'])
    parser.add_argument('--count', type=int, default=1)
    parser.add_argument('--timeout', type=float, default=20.0)
    args = parser.parse_args()
    rclpy.init()
    node = Node('wiring_listener')
    received: list[dict] = []
    if args.which == 'estimator':
        node.create_subscription(EstimatorState, '/uav/estimator/state',
                                 lambda m: received.append(estimator_record(m)), CONTROL)
    else:
        node.create_subscription(FsmState, '/gs/fsm/state',
                                 lambda m: received.append(fsm_record(m)), LATCHED)
    deadline = time.monotonic() + args.timeout
    while len(received) < args.count and time.monotonic() < deadline:
        rclpy.spin_once(node, timeout_sec=0.1)
    node.destroy_node()
    rclpy.try_shutdown()
    print(json.dumps(received), flush=True)
    return 0 if len(received) >= args.count else 3


if __name__ == '__main__':
    sys.exit(main())
