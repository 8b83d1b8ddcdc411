"""Test node: listens to /uav/estimator/state and /sim/truth, prints one JSON line.

Usage: estimator_probe.py --duration S [--warmup S]
Reports the estimator's message rate (from header stamps after the warm-up),
the last status flags, and the attitude error against truth at equal stamps
(matched after listening: which of the two arrives first varies with the load).
"""

from __future__ import annotations

import argparse
import json
import math
import time

import rclpy
from background_spin import spin_in_background
from rclpy.node import Node

from vaa_common.qos import CONTROL
from vaa_msgs.msg import EstimatorState, SimTruth


def quat(q):
    return (q.w, q.x, q.y, q.z)


def angle_deg(a, b):
    dot = abs(sum(x * y for x, y in zip(a, b, strict=True)))
    return math.degrees(2.0 * math.acos(min(1.0, dot)))


def main() -> None:
    """Listen, compare, print JSON."""
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument('--duration', type=float, default=8.0)
    parser.add_argument('--warmup', type=float, default=3.0)
    args = parser.parse_args()
    rclpy.init()
    node = Node('estimator_probe')
    started = time.monotonic()
    stamps: list[float] = []
    truth: dict[int, tuple] = {}
    estimates: dict[int, tuple] = {}
    last: dict[str, object] = {}

    def key(msg):
        return msg.header.stamp.sec * 1_000_000_000 + msg.header.stamp.nanosec

    def on_truth(msg):
        truth[key(msg) // 1_000_000] = quat(msg.attitude)

    def on_state(msg):
        last['state'] = msg
        if time.monotonic() - started < args.warmup:
            return
        stamps.append(key(msg) * 1e-9)
        if msg.initialized:
            estimates[key(msg) // 1_000_000] = quat(msg.attitude)

    node.create_subscription(SimTruth, '/sim/truth', on_truth, CONTROL)
    node.create_subscription(EstimatorState, '/uav/estimator/state', on_state, CONTROL)
    stop_spinning = spin_in_background(node)
    time.sleep(args.warmup + args.duration)
    stop_spinning()              # the callbacks stop adding before the dicts are read
    state = last.get('state')
    # matched at the end: the truth of a stamp may arrive after its estimate (or before)
    errors = [angle_deg(q, truth[ms]) for ms, q in estimates.items() if ms in truth]
    span = stamps[-1] - stamps[0] if len(stamps) > 1 else 0.0
    print(json.dumps({
        'count': len(stamps), 'rate': (len(stamps) - 1) / span if span > 0 else 0.0,
        'initialized': bool(state.initialized) if state else None,
        'inertial_aiding': bool(state.inertial_aiding) if state else None,
        'status': int(state.status) if state else None,
        'compared': len(errors), 'max_error_deg': max(errors) if errors else None,
    }), flush=True)


if __name__ == '__main__':
    main()
