"""Test node: measures the live sim's streams and can command its motors (wiring tests).

Usage: sim_probe.py --duration S [--warmup S] [--thrust N --armed]
Subscribes /uav/imu, /uav/mag, /gs/mocap/pose, /sim/truth with an executor
thread (a spin_once loop cannot keep up with 200 Hz in Python) and prints
one JSON line: per topic the count and the rate computed from the header
stamps received after the warm-up, plus the last truth position.
With --thrust, answers every IMU sample with a vaa_msgs/ActuatorCommand (all
motors) stamped with the sample's stamp, as the flight stack does: the live
sim runs in lockstep and waits for that command after each sample.
"""

from __future__ import annotations

import argparse
import json
import time

import rclpy
from background_spin import spin_in_background
from geometry_msgs.msg import PoseStamped
from rclpy.node import Node
from sensor_msgs.msg import Imu, MagneticField

from vaa_common.qos import CONTROL, SENSOR
from vaa_msgs.msg import ActuatorCommand, SimTruth


def main() -> None:
    """Measure, print JSON, exit."""
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument('--duration', type=float, default=6.0)
    parser.add_argument('--warmup', type=float, default=1.0)
    parser.add_argument('--thrust', type=float, default=None)
    parser.add_argument('--armed', action='store_true')
    args = parser.parse_args()
    rclpy.init()
    node = Node('sim_probe')
    stamps: dict[str, list[float]] = {'/uav/imu': [], '/uav/mag': [], '/gs/mocap/pose': [],
                                      '/sim/truth': []}
    last: dict[str, object] = {}
    started = time.monotonic()

    def record(topic):
        def callback(msg):
            if time.monotonic() - started >= args.warmup:
                stamps[topic].append(msg.header.stamp.sec + msg.header.stamp.nanosec * 1e-9)
            last[topic] = msg
        return callback

    pub = None
    if args.thrust is not None:
        pub = node.create_publisher(ActuatorCommand, '/uav/actuators', CONTROL)
    on_imu = record('/uav/imu')

    def imu_callback(msg):
        on_imu(msg)
        if pub is not None:              # the lockstep answer to this sample
            command = ActuatorCommand(motor_thrust=[args.thrust] * 4, armed=args.armed)
            command.header.stamp = msg.header.stamp
            pub.publish(command)

    node.create_subscription(Imu, '/uav/imu', imu_callback, SENSOR)
    for topic, cls in (('/uav/mag', MagneticField), ('/gs/mocap/pose', PoseStamped)):
        node.create_subscription(cls, topic, record(topic), SENSOR)
    node.create_subscription(SimTruth, '/sim/truth', record('/sim/truth'), CONTROL)
    stop_spinning = spin_in_background(node)
    time.sleep(args.duration)
    stop_spinning()                   # the callbacks stop writing before stamps is read
    result = {}
    for topic, values in stamps.items():
        span = values[-1] - values[0] if len(values) > 1 else 0.0
        result[topic] = {'count': len(values),
                         'rate': (len(values) - 1) / span if span > 0 else 0.0}
    truth = last.get('/sim/truth')
    imu = last.get('/uav/imu')
    result['truth_z'] = truth.position.z if truth else None
    result['imu_frame'] = imu.header.frame_id if imu else None
    result['imu_acc_z'] = imu.linear_acceleration.z if imu else None
    print(json.dumps(result), flush=True)


if __name__ == '__main__':
    main()
