"""The ``ground_station_fsm`` node: the integer-state machine on topics, with a terminal.

Wiring only. The topics, the terminal's commands and the parameters are in
:mod:`ground_station_fsm.usage` (the ``--help`` text); the rules are in the pure
:mod:`~ground_station_fsm.machine` (states, setpoints, commands) and
:mod:`~ground_station_fsm.session` (terminal items, waits, quitting, vehicle
inputs); the terminal's I/O is :mod:`~ground_station_fsm.console`; messages are
converted in :mod:`~ground_station_fsm.conversions`. Time is the node clock
(``use_sim_time`` honoured).
"""

from __future__ import annotations

import os
import signal
import sys
import time
from pathlib import Path

from geometry_msgs.msg import PoseStamped
from rclpy.node import Node

from ground_station_fsm import session as ses
from ground_station_fsm import states as st
from ground_station_fsm.console import Console, Snapshot
from ground_station_fsm.conversions import (
    SetpointEncoder,
    estimate_from_msg,
    fsm_state_msg,
    phone_input_from_msg,
    pose_ned_from_bytes,
    setpoint_from_msg,
)
from ground_station_fsm.machine import (
    ESTIMATOR_STATUS_OK,
    PARAMETERS,
    FsmOutput,
    GroundStationFsm,
    default_value,
    estimator_ready_for_takeoff,
    params_from_values,
)
from ground_station_fsm.trajectories import WaypointError, parse_waypoints
from ground_station_fsm.usage import NODE_NAME, own_arguments, usage_text
from vaa_common.qos import CONTROL, LATCHED, SENSOR
from vaa_common.ros_node import run_node
from vaa_common.ros_params import declare
from vaa_msgs.msg import (
    ControllerStatus,
    EstimatorState,
    FsmCommand,
    FsmState,
    PhoneCommand,
    SimStatus,
    TrajectorySetpoint,
    VehicleCommand,
)

COMMAND_CODES = {'arm': VehicleCommand.ARM, 'disarm': VehicleCommand.DISARM,
                 'kill': VehicleCommand.KILL}


class GroundStationFsmNode(Node):
    """Thin wrapper: topics and stdin -> GroundStationFsm -> topics and stdout."""

    def __init__(self, **node_options) -> None:
        """Declare the parameters, build the machine, create the topics and the terminal."""
        super().__init__(NODE_NAME, **node_options)
        values = {spec.name: self._declare_spec(spec) for spec in PARAMETERS}
        self.machine = GroundStationFsm(params_from_values(values))   # ValueError: exit 2
        self.waypoint_file = str(declare(
            self, 'waypoint_file', '', 'YAML waypoints of state 5 (re-read at each request of 5)'))
        rate = declare(self, 'setpoint_rate', 50.0, '[Hz] /gs/setpoint rate and FSM step rate',
                       5.0, 200.0)
        state_rate = declare(self, 'state_rate', 1.0,
                             '[Hz] /gs/fsm/state repeat rate (also on every change)', 0.1, 50.0)
        phone_timeout = declare(self, 'phone_disconnect_timeout', 2.0,
                                '[s] no PhoneCommand at all for this long = phone disconnected',
                                0.1, 60.0)
        use_terminal = bool(declare(self, 'terminal', True, 'read commands from stdin'))
        self._require_speed = bool(declare(
            self, 'require_sim_at_speed', False,
            'take-off waits for /sim/status at_speed (a simulated graph whose '
            'last 2 s of control periods were all complete)'))
        if self.waypoint_file:
            self._load_waypoints()          # a bad file at start: exit 2
        self.watch = ses.VehicleWatch(float(values['pose_timeout']), phone_timeout)
        self.quit = ses.QuitPolicy()
        self.console = Console(self._now, use_terminal and sys.stdin is not None
                               and sys.stdin.isatty())
        self._last_output: FsmOutput | None = None
        self._last_step_now = 0.0

        self.setpoint_pub = self.create_publisher(TrajectorySetpoint, '/gs/setpoint', CONTROL)
        self._setpoint_encoder = SetpointEncoder()   # publishes bytes: no message build
        self.command_pub = self.create_publisher(VehicleCommand, '/gs/command', CONTROL)
        self.state_pub = self.create_publisher(FsmState, '/gs/fsm/state', LATCHED)
        sub = self.create_subscription
        sub(FsmCommand, '/gs/fsm/command', self.fsm_command_callback, CONTROL)
        sub(TrajectorySetpoint, '/gs/setpoint/external', self.external_callback, CONTROL)
        sub(PhoneCommand, '/gs/phone/command', self.phone_callback, CONTROL)
        sub(EstimatorState, '/uav/estimator/state', self.estimator_callback, CONTROL)
        # 100 Hz Vicon: kept raw with its arrival time, the latest decoded at each step
        self._pose_raw: tuple[bytes, float] | None = None
        sub(PoseStamped, '/gs/mocap/pose', self.pose_callback, SENSOR, raw=True)
        sub(ControllerStatus, '/uav/control/status', self.status_callback, CONTROL)
        self._sim_status: tuple[float, bool, float] | None = None   # (node time, at speed, rtf)
        if self._require_speed:
            self.machine.on_graph_speed(False)
            sub(SimStatus, '/sim/status', self.sim_status_callback, CONTROL)
        self.create_timer(1.0 / rate, self.step_callback)
        self.create_timer(1.0 / state_rate, self.state_callback)

        signal.signal(signal.SIGINT, self._on_sigint)
        self.console.say(f'{NODE_NAME}: state 0 idle; ' + (
            'type help for the states' if use_terminal else 'terminal off'))
        if use_terminal:
            self.console.start()

    def _declare_spec(self, spec) -> float | int:
        """One machine parameter; integer ranges keep their step of 1."""
        default = default_value(spec)
        return declare(self, spec.name, default, spec.description, spec.low, spec.high,
                       step=1 if isinstance(default, int) else 0)

    def _now(self) -> float:
        return self.get_clock().now().nanoseconds * 1e-9

    def _say(self, text: str | None) -> None:
        if text:
            self.console.say(text)

    def _load_waypoints(self) -> None:
        path = Path(os.path.expanduser(self.waypoint_file))
        try:
            points, speed, dwell = parse_waypoints(path.read_text(encoding='utf-8'))
        except OSError as error:
            raise ValueError(f'waypoint_file {path}: {error.strerror}') from None
        except WaypointError as error:
            raise ValueError(f'waypoint_file {path}: {error}') from None
        self.machine.set_waypoints(points, speed, dwell)

    def _request(self, code: int, source: str, now: float) -> None:
        if code == st.WAYPOINTS and self.waypoint_file:
            try:
                self._load_waypoints()
            except ValueError as error:
                self.machine.message = f'refused 5 waypoints ({source}): {error}'
                self._say(self.machine.message)
                return
        self.console.say(self.machine.request(code, source, now)[1])

    # --------------------------------------------------------------- inputs

    def fsm_command_callback(self, msg: FsmCommand) -> None:
        """A state request from a topic (99: stepped at once, so KILL goes out now)."""
        self._request(int(msg.state), msg.source or '/gs/fsm/command', self._now())
        if msg.state == st.KILL:
            self.step_callback()

    def external_callback(self, msg: TrajectorySetpoint) -> None:
        """An external setpoint (state 20); refusals reported, repeated ones every 2 s."""
        ok, message = self.machine.on_external_setpoint(self._now(), setpoint_from_msg(msg))
        if not ok and self.watch.refusal(message, time.monotonic()):
            self._say(message)

    def phone_callback(self, msg: PhoneCommand) -> None:
        """A phone command: buttons, or velocity in {C} for state 17."""
        now = self._now()
        self.watch.phone(msg.client_id, now)
        self._say(self.machine.on_phone(now, phone_input_from_msg(msg))[1])

    def sim_status_callback(self, msg: SimStatus) -> None:
        """The simulator's speed (``require_sim_at_speed``): take-off waits for it."""
        self._sim_status = (self._now(), bool(msg.at_speed), float(msg.real_time_factor))

    def estimator_callback(self, msg: EstimatorState) -> None:
        """Velocity (NED), attitude, yaw and health of the estimate (used at most at 50 Hz)."""
        now = self._now()
        ok = estimator_ready_for_takeoff(msg.initialized, msg.status)
        use, changed = self.watch.estimator(now, ok)
        if not use:
            return
        if changed:
            self._say(ses.estimator_text(ok, bool(msg.initialized), msg.status,
                                         ESTIMATOR_STATUS_OK))
        estimate = estimate_from_msg(msg)
        if estimate is not None:
            velocity_ned, yaw, attitude = estimate
            self.machine.on_vehicle(now, velocity_ned=velocity_ned, yaw=yaw, attitude=attitude,
                                    estimator_ok=ok)
        else:
            self.machine.on_vehicle(now, estimator_ok=False)

    def pose_callback(self, data: bytes) -> None:
        """Keep the latest serialized mocap pose and when it came (used at the next step)."""
        self._pose_raw = (data, self._now())

    def status_callback(self, msg: ControllerStatus) -> None:
        """Armed and landed from the controller."""
        self._say(self.watch.controller_status(bool(msg.armed), bool(msg.landed)))
        self.machine.on_vehicle(self._now(), armed=bool(msg.armed), landed=bool(msg.landed))

    # -------------------------------------------------------------- the step

    def _handle_inputs(self, now: float) -> None:
        """The latest pose, the terminal's lines, the timeouts and the graph speed."""
        if self._pose_raw is not None:
            (data, arrival), self._pose_raw = self._pose_raw, None
            position_ned, yaw = pose_ned_from_bytes(data)
            self.machine.on_vehicle(arrival, position_ned=position_ned, yaw=yaw)
            self._say(self.watch.pose(arrival))
        for item in self.console.drain():
            if isinstance(item, ses.Mark):
                item.event.set()
            elif isinstance(item, ses.Say):
                self.console.say(item.text)
            elif isinstance(item, ses.Closed):
                self.console.say(ses.closed_text(self.machine.state))
            elif isinstance(item, ses.RequestState):
                self._request(item.code, 'terminal', now)
            elif isinstance(item, ses.LandThenQuit):
                self._carry_out(self.quit.on_land_then_quit(), now)
            elif isinstance(item, ses.Quit):
                if self._carry_out(self.quit.on_quit(self.machine.vehicle_airborne()), now):
                    break                   # quitting: the rest of the lines are not read
        self._say(self.watch.pose_check(now))
        for client in self.watch.phones_gone(now):
            self._say(self.machine.on_phone_disconnected(now, client)[1])
        if self._require_speed:
            on_ground_idle = self.machine.state == st.IDLE and \
                not self.machine.vehicle_airborne()
            at_speed, text = self.watch.graph_speed(now, self._sim_status, on_ground_idle)
            self.machine.on_graph_speed(at_speed)
            self._say(text)

    def _carry_out(self, step: ses.QuitStep, now: float) -> bool:
        """Request the landing, then say the lines; True when the node is to stop."""
        if step.land_source is not None:
            self._request(st.LAND, step.land_source, now)
        for text in step.say:
            self._say(text)
        return step.stop

    def step_callback(self) -> None:
        """The FSM step: terminal input, phone presence, setpoint, commands, state."""
        now = self._now()
        self._handle_inputs(now)
        out = self.machine.step(now)
        self._last_output, self._last_step_now = out, now
        airborne = self.machine.vehicle_airborne()
        self.console.snapshot = Snapshot(out.state, out.name, airborne,
                                         self.machine.takeoff_ready(now),
                                         self.console.snapshot.steps + 1)
        stamp_ns = self.get_clock().now().nanoseconds
        for command in out.commands:
            self.command_pub.publish(VehicleCommand(command=COMMAND_CODES[command],
                                                    source=NODE_NAME))
            self.get_logger().debug(f'sent {command}')
        if out.setpoint is not None:
            self.setpoint_pub.publish(self._setpoint_encoder.encode(out.setpoint, stamp_ns))
        for notice in out.notices:
            self.console.say(notice)
        if out.changed:
            self._publish_state(out)
        self.console.redraw_prompt()
        if self._carry_out(self.quit.after_step(out.state, self.machine.vehicle_airborne()),
                           now):
            self._publish_state(out)
            # Stop the node from here: run_node exits with exit_code after a clean
            # teardown (raising SystemExit in a callback would be logged as an error).
            self.exit_code = 1 if self.console.wait_failed else 0
            self.context.try_shutdown()

    def _on_sigint(self, signum, frame) -> None:
        """First SIGINT: land if airborne, then quit (see step); landed or a second: at once."""
        if self.quit.on_sigint(stepped=self._last_output is not None,
                               airborne=self.machine.vehicle_airborne()):
            raise KeyboardInterrupt

    def state_callback(self) -> None:
        """The 1 Hz repeat of /gs/fsm/state."""
        if self._last_output is not None:
            self._publish_state(self._last_output)

    def _publish_state(self, out: FsmOutput) -> None:
        self.state_pub.publish(fsm_state_msg(
            out, out.time_in_state + self._now() - self._last_step_now,
            self.get_clock().now().to_msg()))


NODE_CLASS = GroundStationFsmNode  # the class a process group (vaa_launch.ros_container) builds


def main(args=None) -> None:
    """Run the node until SIGINT or ``q``; ``--help`` prints the usage; exit 2 on bad params."""
    show_usage, error = own_arguments(list(sys.argv[1:] if args is None else args))
    if show_usage:
        print(usage_text())
        return
    if error:
        print(error, file=sys.stderr)
        raise SystemExit(2)
    try:
        run_node(GroundStationFsmNode, NODE_NAME, args, config_errors=(ValueError,))
    except SystemExit as done:
        if done.code not in (0, None):
            raise


if __name__ == '__main__':
    main()
