"""Test node: records mc_quat_pos_control's output and the poses it came from (wiring tests).

Usage: mocap_velocity_probe.py --duration S [--warmup S] [--timeout S]
Subscribes /uav/velocity/measured (vaa_msgs/VelocityMeasurement, CONTROL),
/uav/mocap/pose (PoseStamped, SENSOR) and /sim/truth (vaa_msgs/SimTruth,
CONTROL) with an executor thread. Waits up to --timeout s for the first
measurement, lets --warmup s pass (discovery settles), records the
measurements of the next --duration s and prints one JSON line: every
recorded measurement, the stamp and arrival time (ns) of every pose seen
since the probe started, and the last true position (NED) and attitude (w, x, y, z).
Exit code 1 if no measurement arrived.
"""

from __future__ import annotations

import argparse
import json
import sys
import threading
import time

import rclpy
from geometry_msgs.msg import PoseStamped
from rclpy.executors import ExternalShutdownException, SingleThreadedExecutor
from rclpy.node import Node
from rclpy.qos import QoSProfile

from vaa_common.qos import CONTROL, SENSOR
from vaa_msgs.msg import SimTruth, VelocityMeasurement

# SENSOR's reliability with a deep queue: a recorder starved of the CPU for a second
# (a busy 2-core machine) must not drop the poses it is there to compare with
RECORDING = QoSProfile(depth=500, reliability=SENSOR.reliability,
                       durability=SENSOR.durability)


def stamp_ns(stamp) -> int:
    return stamp.sec * 10**9 + stamp.nanosec


def main() -> None:
    """Record, print JSON, exit."""
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument('--duration', type=float, default=6.0)
    parser.add_argument('--warmup', type=float, default=1.0)
    parser.add_argument('--timeout', type=float, default=20.0)
    args = parser.parse_args()
    rclpy.init()
    node = Node('mocap_velocity_probe')
    lock = threading.Lock()
    poses: list[tuple[int, int]] = []  # (stamp, arrival) ns
    measurements: list[dict] = []
    truth: dict[str, list[float]] = {}
    first = threading.Event()
    window: dict[str, float] = {}  # monotonic start of the recording (s)

    def pose_callback(msg: PoseStamped) -> None:
        with lock:
            poses.append((stamp_ns(msg.header.stamp), time.time_ns()))

    def truth_callback(msg: SimTruth) -> None:
        p, q = msg.position, msg.attitude
        with lock:
            truth.update(position=[p.x, p.y, p.z], attitude=[q.w, q.x, q.y, q.z])

    def measurement_callback(msg: VelocityMeasurement) -> None:
        now = time.monotonic()
        if not first.is_set():
            window['start'] = now + args.warmup
            first.set()
        if not window['start'] <= now < window['start'] + args.duration:
            return
        v, p, q = msg.velocity_world, msg.position_world, msg.attitude
        with lock:
            measurements.append({
                'stamp_ns': stamp_ns(msg.header.stamp), 'arrival_ns': time.time_ns(),
                'frame_id': msg.header.frame_id, 'source': msg.source,
                'velocity': [v.x, v.y, v.z], 'world_valid': msg.world_valid,
                'position': [p.x, p.y, p.z],
                'body_valid': msg.body_valid, 'position_valid': msg.position_valid,
                'attitude_valid': msg.attitude_valid, 'attitude': [q.w, q.x, q.y, q.z],
                'velocity_std': msg.velocity_std, 'rejected': msg.rejected_samples})

    node.create_subscription(PoseStamped, '/uav/mocap/pose', pose_callback, RECORDING)
    node.create_subscription(VelocityMeasurement, '/uav/velocity/measured',
                             measurement_callback, CONTROL)
    node.create_subscription(SimTruth, '/sim/truth', truth_callback, CONTROL)
    executor = SingleThreadedExecutor()
    executor.add_node(node)

    def spin() -> None:
        try:
            executor.spin()
        except ExternalShutdownException:
            pass

    thread = threading.Thread(target=spin, daemon=True)
    thread.start()
    ok = first.wait(args.timeout)
    if ok:
        time.sleep(max(0.0, window['start'] + args.duration - time.monotonic()) + 0.05)
        with lock:
            print(json.dumps({'measurements': measurements, 'poses': poses,
                              'truth': truth}), flush=True)
    else:
        print(f'no /uav/velocity/measured within {args.timeout} s', file=sys.stderr)
    rclpy.try_shutdown()          # makes executor.spin() return
    thread.join(timeout=5.0)
    node.destroy_node()
    sys.exit(0 if ok else 1)


if __name__ == '__main__':
    main()
