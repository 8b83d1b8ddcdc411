"""The ``ground_station_fsm`` node: the integer-state machine on topics, with a terminal.

Wiring only: topics, terminal and parameters are in :mod:`.usage` (the ``--help``);
the rules in the pure :mod:`.station`, :mod:`.machine` and :mod:`.session`; the
terminal's I/O in :mod:`.console`; messages in :mod:`.conversions`. Node clock
(``use_sim_time`` honoured).
"""

from __future__ import annotations

import signal
import sys
import time
from pathlib import Path

from geometry_msgs.msg import PoseStamped
from rclpy.duration import Duration
from rclpy.node import Node

from ground_station_fsm import conversions as cv
from ground_station_fsm import machine as fsm
from ground_station_fsm import states as st
from ground_station_fsm.console import Console, Snapshot
from ground_station_fsm.station import Pose, Station
from ground_station_fsm.usage import NODE_NAME, NODE_PARAMETERS, usage_text
from vaa_common.qos import CONTROL, LATCHED, SENSOR
from vaa_common.ros_node import run_node
from vaa_common.ros_params import declare_table
from vaa_msgs import msg as vm


class GroundStationFsmNode(Node):
    """Thin wrapper: topics and stdin -> :class:`Station` -> topics and stdout."""

    def __init__(self, **node_options) -> None:
        """Declare the parameters, build the station, create the topics and the terminal."""
        super().__init__(NODE_NAME, **node_options)
        machine_values = declare_table(self, fsm.parameter_rows(), integer_step=1)
        own = declare_table(self, NODE_PARAMETERS)
        use_terminal = bool(own['terminal'])
        self.console = Console(self._now, use_terminal and sys.stdin is not None
                               and sys.stdin.isatty())
        # a bad parameter or waypoint file: ValueError, exit 2 (run_node)
        self.station = Station.from_parameters(machine_values, own, self.console.say, _read_text)
        pub = self.create_publisher
        self.setpoint_pub = pub(vm.TrajectorySetpoint, '/gs/setpoint', CONTROL)
        self._setpoint_encoder = cv.SetpointEncoder()   # publishes bytes: no message build
        self.command_pub = pub(vm.VehicleCommand, '/gs/command', CONTROL)
        self.state_pub = pub(vm.FsmState, '/gs/fsm/state', LATCHED)
        sub = self.create_subscription
        sub(vm.FsmCommand, '/gs/fsm/command', self.fsm_command_callback, CONTROL)
        sub(vm.TrajectorySetpoint, '/gs/setpoint/external', self.external_callback, CONTROL)
        sub(vm.PhoneCommand, '/gs/phone/command', self.phone_callback, CONTROL)
        sub(vm.EstimatorState, '/uav/estimator/state', self.estimator_callback, CONTROL)
        # 100 Hz Vicon: kept raw with its arrival time, the latest decoded at each step
        self._pose_raw: tuple[bytes, float] | None = None
        pose_sub = sub(PoseStamped, '/gs/mocap/pose', self.pose_callback, SENSOR, raw=True)
        # wait_for_recorder: the recorder hears the FSM (its state) and the vehicle (the pose)
        self._recorder = (str(own['wait_for_recorder']),
                          (self.state_pub.topic_name, pose_sub.topic_name))
        sub(vm.ControllerStatus, '/uav/control/status', self.status_callback, CONTROL)
        if self.station.require_sim_at_speed:
            sub(vm.SimStatus, '/sim/status', self.sim_status_callback, CONTROL)
        self.create_timer(1.0 / own['setpoint_rate'], self.step_callback)
        self.create_timer(1.0 / own['state_rate'], self.state_callback)
        signal.signal(signal.SIGINT, self._on_sigint)
        self.console.say(f'{NODE_NAME}: state 0 idle; ' + (
            'type help for the states' if use_terminal else 'terminal off'))
        if use_terminal:
            self.console.start()

    def _now(self) -> float:
        return self.get_clock().now().nanoseconds * 1e-9

    # --------------------------------------------------------------- inputs

    def fsm_command_callback(self, msg: vm.FsmCommand) -> None:
        """A state request from a topic (99: stepped at once, so KILL goes out now)."""
        self.station.request(int(msg.state), msg.source or '/gs/fsm/command', self._now())
        if msg.state == st.KILL:
            self.step_callback()

    def external_callback(self, msg: vm.TrajectorySetpoint) -> None:
        """An external setpoint (state 20)."""
        self.station.on_external_setpoint(self._now(), cv.setpoint_from_msg(msg),
                                          time.monotonic())

    def phone_callback(self, msg: vm.PhoneCommand) -> None:
        """A phone command: buttons, or velocity in {C} for state 17."""
        self.station.on_phone(self._now(), cv.phone_input_from_msg(msg))

    def sim_status_callback(self, msg: vm.SimStatus) -> None:
        """The simulator's speed (``require_sim_at_speed``): take-off waits for it."""
        self.station.on_sim_status(self._now(), bool(msg.at_speed), float(msg.real_time_factor))

    def estimator_callback(self, msg: vm.EstimatorState) -> None:
        """Velocity (NED), attitude, yaw and health of the estimate (decoded at most at 50 Hz)."""
        self.station.on_estimator(self._now(), bool(msg.initialized), int(msg.status),
                                  lambda: cv.estimate_from_msg(msg))

    def pose_callback(self, data: bytes) -> None:
        """Keep the latest serialized mocap pose and when it came (used at the next step)."""
        self._pose_raw = (data, self._now())

    def status_callback(self, msg: vm.ControllerStatus) -> None:
        """Armed and landed from the controller."""
        self.station.on_controller(self._now(), bool(msg.armed), bool(msg.landed))

    # -------------------------------------------------------------- the step

    def _take_pose(self) -> Pose | None:
        """The latest mocap pose since the last step, decoded (NED), or None."""
        if self._pose_raw is None:
            return None
        (data, arrival), self._pose_raw = self._pose_raw, None
        return (*cv.pose_ned_from_bytes(data), arrival)

    def step_callback(self) -> None:
        """The FSM step: inputs, setpoint, commands, state, then the quit policy."""
        now = self._now()
        if self.station.waits_for_recorder:
            name, topics = self._recorder
            self.station.on_recorder(all(any(name in info.node_name for info in
                                             self.get_subscriptions_info_by_topic(topic))
                                         for topic in topics))
        out = self.station.step(now, self.console.drain(), self._take_pose())
        machine = self.station.machine
        self.console.snapshot = Snapshot(out.state, out.name, machine.vehicle_airborne(),
                                         machine.takeoff_ready(now),
                                         self.console.snapshot.steps + 1)
        stamp_ns = self.get_clock().now().nanoseconds
        for command in out.commands:
            self.command_pub.publish(cv.vehicle_command_msg(command, NODE_NAME))
            self.get_logger().debug(f'sent {command}')
        if out.setpoint is not None:
            self.setpoint_pub.publish(self._setpoint_encoder.encode(out.setpoint, stamp_ns))
        for notice in out.notices:
            self.console.say(notice)
        if out.changed:
            self._publish_state(out)
        self.console.redraw_prompt()
        if self.station.after_step(out, now):
            self._publish_state(out)     # the last state reaches its readers (a recorder) first
            self.state_pub.wait_for_all_acked(Duration(seconds=1.0))
            # Stop the node from here: run_node exits with exit_code after a clean
            # teardown (raising SystemExit in a callback would be logged as an error).
            self.exit_code = 1 if self.console.wait_failed else 0
            self.context.try_shutdown()

    def _on_sigint(self, signum, frame) -> None:
        """First SIGINT: land if airborne, then quit (see step); landed or a second: at once."""
        if self.station.on_sigint():   # not KeyboardInterrupt: raised in rclpy's C++ it crashed
            self.context.try_shutdown()  # ("Unable to convert call argument"), exit 1

    def state_callback(self) -> None:
        """The 1 Hz repeat of /gs/fsm/state."""
        if self.station.last is not None:
            self._publish_state(self.station.last)

    def _publish_state(self, out: fsm.FsmOutput) -> None:
        self.state_pub.publish(cv.fsm_state_msg(out, self.station.time_in_state(self._now()),
                                                self.get_clock().now().to_msg()))


def _read_text(path: str) -> str:
    """The text of the file ``path`` (``~`` expanded): the waypoint file."""
    return Path(path).expanduser().read_text(encoding='utf-8')


NODE_CLASS = GroundStationFsmNode  # the class a process group (vaa_launch.ros_container) builds


def main(args=None) -> None:
    """Run the node until SIGINT or ``q``; ``--help`` prints the usage; exit 2 on bad params."""
    run_node(GroundStationFsmNode, NODE_NAME, args, config_errors=(ValueError,),
             usage=usage_text, strict_args=True)


if __name__ == '__main__':
    main()
