"""Test node: flies the live graph through the ground-station topics, then goes silent.

Publishes /gs/setpoint (position hold at 1 m, 20 Hz) for --fly seconds after
the estimator is initialised, sends ARM on /gs/command, then stops sending
and listens for --listen seconds. Prints one JSON line: the highest truth
altitude, the (mode, failsafe) sequence of /uav/control/status, whether it
ended disarmed, and the final truth altitude.

Every duration (--fly, --listen, --mark, the times after KILL) is simulated
time, read from the /sim/truth stamps: the live sim runs in lockstep, slower
than the wall clock on a busy machine. The wall clock only bounds a hang.
"""

from __future__ import annotations

import argparse
import json
import time

import rclpy
from background_spin import spin_in_background
from pilot_common import SimTime, status_tracker, tilt_deg, wait_until
from rclpy.node import Node

from vaa_common.qos import CONTROL
from vaa_msgs.msg import (
    ActuatorCommand,
    ControllerStatus,
    EstimatorState,
    SimTruth,
    TrajectorySetpoint,
    VehicleCommand,
)


def main() -> None:
    """Fly, go silent, report."""
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument('--fly', type=float, default=6.0)
    parser.add_argument('--listen', type=float, default=14.0)
    parser.add_argument('--kill', action='store_true',
                        help='send KILL instead of going silent; report the actuator messages')
    parser.add_argument('--mark', type=float, default=None,
                        help="print 'flown S s' after S s of simulated flight (S < --fly)")
    args = parser.parse_args()
    rclpy.init()
    node = Node('controller_pilot')
    sp_pub = node.create_publisher(TrajectorySetpoint, '/gs/setpoint', CONTROL)
    cmd_pub = node.create_publisher(VehicleCommand, '/gs/command', CONTROL)
    seen = {'initialized': False, 'max_alt': 0.0, 'alt': 0.0, 'status': [], 'armed': None}

    def on_state(msg):
        seen['initialized'] = seen['initialized'] or msg.initialized

    seen['max_tilt_deg'] = 0.0
    sim = SimTime()

    def on_truth(msg):
        sim.update(msg)
        seen['alt'] = -msg.position.z
        seen['max_alt'] = max(seen['max_alt'], seen['alt'])
        q = msg.attitude
        tilt = tilt_deg(q)
        if tilt > seen['max_tilt_deg']:
            seen['max_tilt_deg'] = tilt
            seen['max_tilt_at'] = [round(sim.now, 2), round(seen['alt'], 3)]   # sim time

    node.create_subscription(EstimatorState, '/uav/estimator/state', on_state, CONTROL)
    node.create_subscription(SimTruth, '/sim/truth', on_truth, CONTROL)
    node.create_subscription(ControllerStatus, '/uav/control/status', status_tracker(seen),
                             CONTROL)
    seen['after_kill'] = []
    kill_time = [None]

    def on_actuators(msg):
        if kill_time[0] is not None:        # [s] of simulated time: the command's stamp
            stamp = msg.header.stamp.sec + msg.header.stamp.nanosec * 1e-9
            seen['after_kill'].append([stamp - kill_time[0], bool(msg.armed),
                                       max(msg.motor_thrust)])

    node.create_subscription(ActuatorCommand, '/uav/actuators', on_actuators, CONTROL)
    stop_spinning = spin_in_background(node)
    wait_until(lambda: seen['initialized'], 120.0, 'initialised estimate')

    def hold_setpoint() -> None:
        sp = TrajectorySetpoint(mode=TrajectorySetpoint.MODE_POSITION,
                                yaw_mode=TrajectorySetpoint.YAW_ANGLE)
        sp.position.z = -1.0
        sp_pub.publish(sp)

    # ARM (repeated every 0.5 s until the controller reports armed, as a ground station does)
    next_arm = [time.monotonic() + 0.3]

    def hold_and_arm() -> None:
        hold_setpoint()
        if time.monotonic() >= next_arm[0]:
            cmd_pub.publish(VehicleCommand(command=VehicleCommand.ARM, source='pilot'))
            next_arm[0] += 0.5
    wait_until(lambda: seen['armed'] is True, 120.0, 'armed status', hold_and_arm, 0.05)
    print('ARM sent', flush=True)
    marked = args.mark is None
    for flown in sim.during(args.fly):
        hold_setpoint()
        if not marked and flown >= args.mark:
            print(f'flown {args.mark:g} s', flush=True)
            marked = True
    seen['alt_when_silent'] = seen['alt']
    if args.kill:
        kill_time[0] = sim.now
        cmd_pub.publish(VehicleCommand(command=VehicleCommand.KILL, source='pilot'))
    for _ in sim.during(args.listen):
        pass
    stop_spinning()                   # the callbacks stop writing before seen is read
    seen['after_kill'] = seen['after_kill'][:50]
    print(json.dumps(seen), flush=True)


if __name__ == '__main__':
    main()
