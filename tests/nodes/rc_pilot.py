"""Test node: a pilot on the RC transmitter of the live graph, then the transmitter fails.

Sets the simulator's RC (/sim/rc/set, 50 Hz), which the simulator publishes as
/uav/rc: manual mode (channel 5 low), attitude sticks, throttle idle; sends
ARM; then flies as a pilot would, holding about 1 m with the throttle stick
(its own altitude loop on /sim/truth). After --attitude seconds it flips the
stick-mode switch to velocity sticks and pushes pitch forward (--pitch) for
--forward seconds, centres it, and then the transmitter fails (valid = false)
for --listen seconds. Prints one JSON line: the (mode, failsafe) sequence of
/uav/control/status, the highest tilt in manual flight, the mean north
velocity over the last second of the forward push, the altitude when the
link failed, and the final altitude and arming. Every phase is counted in
simulated time (the /sim/truth stamps; the live sim runs in lockstep); the
wall clock only bounds a hang.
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
from vaa_msgs.msg import ControllerStatus, EstimatorState, RcInput, SimTruth, VehicleCommand

MANUAL, AUTO = -1.0, 1.0            # channel 5 (index 4)
ATTITUDE_STICKS, VELOCITY_STICKS = -1.0, 1.0   # index 5


def main() -> None:
    """Arm in manual, fly on the sticks, then lose the transmitter; report."""
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument('--attitude', type=float, default=6.0,
                        help='seconds on the attitude sticks (take-off, hold 1 m)')
    parser.add_argument('--forward', type=float, default=4.0,
                        help='seconds of forward pitch stick in velocity-stick mode')
    parser.add_argument('--pitch', type=float, default=0.5, help='pitch stick [-1, 1]')
    parser.add_argument('--listen', type=float, default=12.0,
                        help='seconds to watch after the transmitter failed')
    args = parser.parse_args()
    rclpy.init()
    node = Node('rc_pilot')
    rc_pub = node.create_publisher(RcInput, '/sim/rc/set', CONTROL)
    cmd_pub = node.create_publisher(VehicleCommand, '/gs/command', CONTROL)
    seen = {'initialized': False, 'alt': 0.0, 'vz_up': 0.0, 'v_north': 0.0, 'tilt_deg': 0.0,
            'status': [], 'armed': None}

    def on_state(msg: EstimatorState) -> None:
        seen['initialized'] = seen['initialized'] or (
            msg.initialized and msg.status == EstimatorState.STATUS_OK)

    sim = SimTime()

    def on_truth(msg: SimTruth) -> None:
        sim.update(msg)
        seen['alt'] = -msg.position.z
        seen['vz_up'] = -msg.velocity.z
        seen['v_north'] = msg.velocity.x
        q = msg.attitude
        seen['tilt_deg'] = tilt_deg(q)

    node.create_subscription(EstimatorState, '/uav/estimator/state', on_state, CONTROL)
    node.create_subscription(SimTruth, '/sim/truth', on_truth, CONTROL)
    node.create_subscription(ControllerStatus, '/uav/control/status', status_tracker(seen),
                             CONTROL)
    stop_spinning = spin_in_background(node)

    def send(roll: float, pitch: float, throttle: float, stick_mode: float,
             valid: bool = True) -> None:
        msg = RcInput(valid=valid)
        msg.header.stamp = node.get_clock().now().to_msg()
        msg.channels = [roll, pitch, throttle, 0.0, MANUAL, stick_mode, 0.0, 0.0]
        rc_pub.publish(msg)

    def throttle_for_1m() -> float:
        """The pilot's altitude hold: hover is the centre of the stick."""
        stick = 0.6 * (1.0 - seen['alt']) - 0.5 * seen['vz_up']
        return max(-0.6, min(0.6, stick))

    def idle_sticks() -> None:
        send(0.0, 0.0, -1.0, ATTITUDE_STICKS)       # throttle idle: ARM needs it low

    wait_until(lambda: seen['initialized'], 120.0, 'initialised estimate', idle_sticks)
    # Until the estimate is good the controller reports (LAND, ESTIMATOR_INVALID) even on
    # the ground; a pilot arms once it shows MANUAL without a failsafe, and the flight's
    # status sequence starts there (on a busy machine the pilot may start first).
    manual = [[ControllerStatus.MODE_MANUAL, ControllerStatus.FAILSAFE_NONE]]
    wait_until(lambda: seen['status'][-1:] == manual, 60.0,
               'MANUAL status without a failsafe', idle_sticks)
    del seen['status'][:-1]            # in place: the spin thread appends to this list
    next_arm = [time.monotonic() + 0.3]

    def idle_and_arm() -> None:
        idle_sticks()
        if time.monotonic() >= next_arm[0]:
            cmd_pub.publish(VehicleCommand(command=VehicleCommand.ARM, source='rc_pilot'))
            next_arm[0] += 0.5
    wait_until(lambda: seen['armed'] is True, 120.0, 'armed status', idle_and_arm)
    seen['max_manual_tilt_deg'] = 0.0
    for _ in sim.during(args.attitude, period=0.02):
        send(0.0, 0.0, throttle_for_1m(), ATTITUDE_STICKS)
        if seen['alt'] > 0.3:
            seen['max_manual_tilt_deg'] = max(seen['max_manual_tilt_deg'], seen['tilt_deg'])
    seen['alt_attitude'] = seen['alt']
    north = []
    for elapsed in sim.during(args.forward, period=0.02):
        send(0.0, args.pitch, throttle_for_1m(), VELOCITY_STICKS)
        if elapsed > args.forward - 1.0:
            north.append(seen['v_north'])
    seen['v_north_forward'] = sum(north) / max(len(north), 1)
    for _ in sim.during(2.0, period=0.02):
        send(0.0, 0.0, throttle_for_1m(), VELOCITY_STICKS)
    seen['alt_when_lost'] = seen['alt']
    for _ in sim.during(args.listen, period=0.02):
        send(0.0, 0.0, 0.0, VELOCITY_STICKS, valid=False)   # the receiver lost the link
    stop_spinning()                   # the callbacks stop writing before seen is read
    print(json.dumps(seen), flush=True)


if __name__ == '__main__':
    main()
