"""Test node: a tiny stand-in vehicle for the ground_station_fsm wiring test.

Publishes /uav/estimator/state (initialised, status OK, level, 50 Hz),
/gs/mocap/pose (map ENU, 50 Hz) and /uav/control/status (20 Hz). The
position follows /gs/setpoint (position modes: velocity feed-forward plus
2/s times the position error; velocity mode: the velocity), only while
armed; disarmed it sits on the ground. ARM on /gs/command arms, KILL
disarms at once, DISARM disarms when landed. Landed = on the ground (z
above -0.02 m NED) and not asked to climb.

Prints one JSON line on stdout per change of /gs/fsm/state (state, name,
accepted_from, message) and per command received. Reads stdin: a line
``fsm N [SOURCE]`` publishes vaa_msgs/FsmCommand {state: N, source: SOURCE}
on /gs/fsm/command (reliable, volatile, depth 10: what ``ros2 topic pub``
uses). Runs until SIGINT.

``--observe``: no vehicle at all (for a graph with the real simulator and
controller): only reports /gs/fsm/state, /uav/control/status changes (armed,
landed, mode, failsafe) and, about 10 times a second, the vehicle's NED
position from the simulated Vicon (/gs/mocap/pose: cheaper than the 200 Hz
/sim/truth, and millimetre-accurate).
"""

from __future__ import annotations

import argparse
import json
import sys
import threading
import time

import rclpy
from geometry_msgs.msg import PoseStamped
from rclpy.executors import ExternalShutdownException
from rclpy.node import Node

from vaa_common.qos import CONTROL, LATCHED, SENSOR
from vaa_msgs.msg import (
    ControllerStatus,
    EstimatorState,
    FsmCommand,
    FsmState,
    TrajectorySetpoint,
    VehicleCommand,
)

DT = 0.02
GAIN = 2.0          # [1/s] position error -> velocity


def say(record: dict) -> None:
    """One JSON line on stdout."""
    record['t'] = time.monotonic()
    sys.stdout.write(json.dumps(record) + '\n')
    sys.stdout.flush()


class FsmVehicleStub(Node):
    """Follows the setpoints, answers the commands, reports what it sees."""

    def __init__(self, observe: bool) -> None:
        super().__init__('fsm_observer' if observe else 'fsm_vehicle_stub')
        self.last: dict[str, tuple] = {}
        self.pose_t = 0.0
        self.p = [0.0, 0.0, 0.0]           # NED [m]
        self.v = [0.0, 0.0, 0.0]
        self.armed = False
        self.sp: TrajectorySetpoint | None = None
        self.tick = 0
        self.fsm_pub = self.create_publisher(FsmCommand, '/gs/fsm/command', CONTROL)
        self.create_subscription(FsmState, '/gs/fsm/state', self.on_fsm_state, LATCHED)
        if observe:
            self.create_subscription(ControllerStatus, '/uav/control/status', self.on_status,
                                     CONTROL)
            self.create_subscription(PoseStamped, '/gs/mocap/pose', self.on_pose, SENSOR)
            return
        self.state_pub = self.create_publisher(EstimatorState, '/uav/estimator/state', CONTROL)
        self.pose_pub = self.create_publisher(PoseStamped, '/gs/mocap/pose', SENSOR)
        self.status_pub = self.create_publisher(ControllerStatus, '/uav/control/status',
                                                CONTROL)
        self.create_subscription(TrajectorySetpoint, '/gs/setpoint', self.on_setpoint, CONTROL)
        self.create_subscription(VehicleCommand, '/gs/command', self.on_command, CONTROL)
        self.create_timer(DT, self.on_timer)

    def changed(self, kind: str, key: tuple) -> bool:
        if self.last.get(kind) == key:
            return False
        self.last[kind] = key
        return True

    def on_fsm_state(self, msg: FsmState) -> None:
        key = (int(msg.state), msg.name, msg.accepted_from, msg.message)
        if self.changed('state', key):
            say({'state': key[0], 'name': key[1], 'from': key[2], 'message': key[3]})

    def on_status(self, msg: ControllerStatus) -> None:
        key = (bool(msg.armed), bool(msg.landed), int(msg.mode), int(msg.failsafe))
        if self.changed('status', key):
            say(dict(zip(('armed', 'landed', 'mode', 'failsafe'), key, strict=True)))

    def on_pose(self, msg: PoseStamped) -> None:
        now = time.monotonic()
        if now - self.pose_t >= 0.1:
            self.pose_t = now
            p = msg.pose.position
            say({'position': [p.y, p.x, -p.z]})          # ENU -> NED

    def on_setpoint(self, msg: TrajectorySetpoint) -> None:
        self.sp = msg

    def on_command(self, msg: VehicleCommand) -> None:
        say({'command': int(msg.command)})
        if msg.command == VehicleCommand.ARM:
            self.armed = True
        elif msg.command == VehicleCommand.KILL or (
                msg.command == VehicleCommand.DISARM and self.landed()):
            self.armed = False

    def commanded_velocity(self) -> list[float]:
        sp = self.sp
        if not self.armed or sp is None:
            return [0.0, 0.0, 0.0]
        v = [sp.velocity.x, sp.velocity.y, sp.velocity.z]
        if sp.mode in (TrajectorySetpoint.MODE_POSITION,
                       TrajectorySetpoint.MODE_POSITION_VELOCITY):
            target = [sp.position.x, sp.position.y, sp.position.z]
            v = [v[i] + GAIN * (target[i] - self.p[i]) for i in range(3)]
        return v

    def landed(self) -> bool:
        return self.p[2] > -0.02 and self.commanded_velocity()[2] >= 0.0

    def on_timer(self) -> None:
        self.v = self.commanded_velocity()
        self.p = [self.p[i] + self.v[i] * DT for i in range(3)]
        if self.p[2] > 0.0 or not self.armed:
            self.p[2] = 0.0
        stamp = self.get_clock().now().to_msg()
        pose = PoseStamped()
        pose.header.stamp, pose.header.frame_id = stamp, 'map'
        pose.pose.position.x, pose.pose.position.y, pose.pose.position.z = (
            self.p[1], self.p[0], -self.p[2])             # NED -> ENU
        # nose north (NED yaw 0) = FLU x along ENU y: 90 deg about ENU z
        pose.pose.orientation.w = pose.pose.orientation.z = 0.5 ** 0.5
        self.pose_pub.publish(pose)
        state = EstimatorState(status=EstimatorState.STATUS_OK, initialized=True,
                               inertial_aiding=True)
        state.header.stamp, state.header.frame_id = stamp, 'ned'
        state.attitude.w = 1.0                             # level, heading north
        state.velocity_world.x, state.velocity_world.y, state.velocity_world.z = self.v
        self.state_pub.publish(state)
        self.tick += 1
        if self.tick % 2 == 0:
            status = ControllerStatus(armed=self.armed, landed=self.landed())
            status.header.stamp = stamp
            self.status_pub.publish(status)


def read_stdin(node: FsmVehicleStub) -> None:
    """``fsm N [SOURCE]`` lines -> FsmCommand."""
    for line in sys.stdin:
        words = line.split()
        if len(words) >= 2 and words[0] == 'fsm':
            source = ' '.join(words[2:]) if len(words) > 2 else ''
            node.fsm_pub.publish(FsmCommand(state=int(words[1]), source=source))


def main() -> None:
    """Spin until SIGINT."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument('--observe', action='store_true', help='report only, no vehicle')
    args = parser.parse_args()
    rclpy.init()
    node = FsmVehicleStub(args.observe)
    threading.Thread(target=read_stdin, args=(node,), daemon=True).start()
    try:
        rclpy.spin(node)
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    finally:
        node.destroy_node()
        rclpy.try_shutdown()


if __name__ == '__main__':
    main()
