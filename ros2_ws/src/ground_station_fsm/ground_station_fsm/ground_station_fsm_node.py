r"""The ``ground_station_fsm`` node: the integer-state machine on topics, with a terminal.

Usage::

    ground_station_fsm [--ros-args --params-file ground_station_fsm.yaml -p name:=value ...]
    printf '1\nsleep 8\n7\nsleep 14\n3\n' | ground_station_fsm     # a scripted flight

Publishes /gs/setpoint (vaa_msgs/TrajectorySetpoint, FRAME_WORLD, fenced;
``setpoint_rate`` 50 Hz, CONTROL QoS; nothing in 0 and 99), /gs/command
(vaa_msgs/VehicleCommand ARM/DISARM/KILL, CONTROL) and /gs/fsm/state
(vaa_msgs/FsmState, LATCHED = transient local, on every change and at
``state_rate`` 1 Hz). Subscribes /gs/fsm/command (vaa_msgs/FsmCommand,
reliable volatile depth 10, so ``ros2 topic pub /gs/fsm/command
vaa_msgs/msg/FsmCommand "{state: 2}"`` works), /gs/setpoint/external
(TrajectorySetpoint for state 20, CONTROL), /gs/phone/command
(vaa_msgs/PhoneCommand, CONTROL), /uav/estimator/state (EstimatorState:
velocity, attitude/yaw, health; CONTROL), /gs/mocap/pose
(geometry_msgs/PoseStamped, map ENU / base_link FLU, SENSOR: the position)
and /uav/control/status (ControllerStatus: armed, landed; CONTROL).
Rename any of them with ``-r from:=to``; across the radio, take the
estimate from its 10 Hz telemetry with
``-r /uav/estimator/state:=/gs/estimator/state`` (about half the CPU).

The terminal (parameter ``terminal``, default true) reads stdin in a thread,
one command per line (ground_station_fsm.terminal): an integer 0-99, help,
q, sleep SECONDS, # comments. On a TTY it shows the prompt ``[2 hover]> ``;
on a pipe there is no prompt, and end of input does NOT stop the node: it
keeps flying the last state (stop it with SIGINT, or end the script with q).
Every request (terminal, topic or phone), accepted or refused, and every
automatic transition is one line on stdout, as are the vehicle's inputs
starting and stopping (``vehicle: mocap pose received``, ``vehicle:
estimator healthy``, ``vehicle: controller status received ...``). ``q`` on the ground quits at
once; airborne it asks ``land (3) and quit after touchdown? [y/N]`` on a
TTY and just does so from a script. Ctrl-D on a TTY is ``q``.

Parameters (read-only; config/ground_station_fsm.yaml lists them all with
their ranges): the FSM's, the trajectories' and the geofence's (see
ground_station_fsm.machine.PARAMETERS), plus ``waypoint_file`` (YAML for
state 5, re-read at every request of 5), ``setpoint_rate``, ``state_rate``,
``phone_disconnect_timeout``, ``terminal`` and ``require_sim_at_speed``
(take-off waits until /sim/status says the simulated graph runs at speed:
every control period of the last 2 s complete). A bad value exits with code 2.
Time is the node clock (``use_sim_time`` honoured): the step timer, the
timeouts and a script's ``sleep`` and ``wait`` all run on simulated time in a
lockstep simulation, so a script means the same flight on a slow machine.
"""

from __future__ import annotations

import math
import os
import queue
import signal
import sys
import threading
import time
from pathlib import Path

from geometry_msgs.msg import PoseStamped, Vector3
from rcl_interfaces.msg import FloatingPointRange, IntegerRange, ParameterDescriptor
from rclpy.node import Node
from rclpy.serialization import deserialize_message

from ground_station_fsm import states as st
from ground_station_fsm import terminal as term
from ground_station_fsm.conversions import SetpointEncoder
from ground_station_fsm.machine import (
    PARAMETERS,
    FsmOutput,
    GroundStationFsm,
    PhoneInput,
    default_value,
    estimator_ready_for_takeoff,
    params_from_values,
)
from ground_station_fsm.trajectories import (
    Setpoint,
    WaypointError,
    parse_waypoints,
)
from vaa_common.conversions import quaternion_to_np, vector3_to_np
from vaa_common.frames import enu_to_ned, q_enu_flu_to_q_ned_frd
from vaa_common.qos import CONTROL, LATCHED, SENSOR
from vaa_common.ros_node import run_node
from vaa_common.rotations import yaw_of_quaternion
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

NODE_NAME = 'ground_station_fsm'
COMMAND_CODES = {'arm': VehicleCommand.ARM, 'disarm': VehicleCommand.DISARM,
                 'kill': VehicleCommand.KILL}
REFUSAL_REPEAT_S = 2.0     # the same refused external setpoint is reported this often
ESTIMATOR_PERIOD_S = 0.02  # estimator states (200 Hz) are used at most at 50 Hz
SIM_STATUS_TIMEOUT_S = 2.0  # [s] of node time: a /sim/status older than this is not at speed
#: a script's sleep/wait on simulated time gives up after this many times its length in wall
#: time (a real-time factor below 0.1 means the simulation has stopped)
WALL_TIME_LIMIT_FACTOR = 10.0


def _float_range(text: str, low: float, high: float) -> ParameterDescriptor:
    return ParameterDescriptor(description=text, read_only=True, floating_point_range=[
        FloatingPointRange(from_value=float(low), to_value=float(high))])


def _int_range(text: str, low: int, high: int) -> ParameterDescriptor:
    return ParameterDescriptor(description=text, read_only=True, integer_range=[
        IntegerRange(from_value=int(low), to_value=int(high), step=1)])


def _vector(msg: Vector3) -> tuple[float, float, float]:
    return (float(msg.x), float(msg.y), float(msg.z))


def setpoint_from_msg(msg: TrajectorySetpoint) -> Setpoint:
    """The pure Setpoint of a TrajectorySetpoint message (fields copied, no checks)."""
    return Setpoint(int(msg.mode), int(msg.frame), _vector(msg.position),
                    _vector(msg.velocity), _vector(msg.acceleration), int(msg.yaw_mode),
                    float(msg.yaw), float(msg.yaw_rate))


class GroundStationFsmNode(Node):
    """Thin wrapper: topics and stdin -> GroundStationFsm -> topics and stdout."""

    def __init__(self, **node_options) -> None:
        """Declare the parameters, build the machine, create the topics and the terminal."""
        super().__init__(NODE_NAME, **node_options)
        values = {}
        for spec in PARAMETERS:
            default = default_value(spec)
            if isinstance(default, int):
                descriptor = _int_range(spec.description, int(spec.low), int(spec.high))
            else:
                descriptor = _float_range(spec.description, spec.low, spec.high)
            values[spec.name] = self.declare_parameter(spec.name, default, descriptor).value
        self.machine = GroundStationFsm(params_from_values(values))   # ValueError: exit 2
        self.waypoint_file = str(self.declare_parameter(
            'waypoint_file', '', ParameterDescriptor(
                description='YAML waypoints of state 5 (re-read at each request of 5)',
                read_only=True)).value)
        rate = self.declare_parameter('setpoint_rate', 50.0, _float_range(
            '[Hz] /gs/setpoint rate and FSM step rate', 5.0, 200.0)).value
        state_rate = self.declare_parameter('state_rate', 1.0, _float_range(
            '[Hz] /gs/fsm/state repeat rate (also on every change)', 0.1, 50.0)).value
        self.phone_disconnect_timeout = self.declare_parameter(
            'phone_disconnect_timeout', 2.0, _float_range(
                '[s] no PhoneCommand at all for this long = phone disconnected', 0.1,
                60.0)).value
        use_terminal = bool(self.declare_parameter('terminal', True, ParameterDescriptor(
            description='read commands from stdin', read_only=True)).value)
        require_speed = bool(self.declare_parameter('require_sim_at_speed', False,
                                                    ParameterDescriptor(
            description='take-off waits for /sim/status at_speed (a simulated graph whose '
                        'last 2 s of control periods were all complete)', read_only=True)).value)
        if self.waypoint_file:
            self._load_waypoints()          # a bad file at start: exit 2

        self.setpoint_pub = self.create_publisher(TrajectorySetpoint, '/gs/setpoint', CONTROL)
        self._setpoint_encoder = SetpointEncoder()   # publishes bytes: no message build
        self.command_pub = self.create_publisher(VehicleCommand, '/gs/command', CONTROL)
        self.state_pub = self.create_publisher(FsmState, '/gs/fsm/state', LATCHED)
        self.create_subscription(FsmCommand, '/gs/fsm/command', self.fsm_command_callback,
                                 CONTROL)
        self.create_subscription(TrajectorySetpoint, '/gs/setpoint/external',
                                 self.external_callback, CONTROL)
        self.create_subscription(PhoneCommand, '/gs/phone/command', self.phone_callback,
                                 CONTROL)
        self.create_subscription(EstimatorState, '/uav/estimator/state',
                                 self.estimator_callback, CONTROL)
        # 100 Hz Vicon: kept raw with its arrival time, the latest decoded at each step
        self._pose_raw: tuple[bytes, float] | None = None
        self.create_subscription(PoseStamped, '/gs/mocap/pose', self.pose_callback, SENSOR,
                                 raw=True)
        self.create_subscription(ControllerStatus, '/uav/control/status',
                                 self.status_callback, CONTROL)
        self._sim_status: tuple[float, bool, float] | None = None   # (node time, at speed, rtf)
        self._at_speed_said: bool | None = None
        if require_speed:
            self.machine.on_graph_speed(False)
            self.create_subscription(SimStatus, '/sim/status', self.sim_status_callback, CONTROL)
        self._require_speed = require_speed
        self.create_timer(1.0 / rate, self.step_callback)
        self.create_timer(1.0 / state_rate, self.state_callback)

        self._last_output: FsmOutput | None = None
        # vehicle inputs, announced on stdout when they start and stop
        self._pose_t: float | None = None
        self._pose_stale = True
        self._estimator_ok: bool | None = None
        self._estimator_used = -math.inf
        self._status_seen = False
        self._pose_timeout = float(values['pose_timeout'])
        self._phone_clients: dict[str, float] = {}
        self._refusal = ('', -math.inf)
        self._quit_after_landing = False
        self._quitting = False
        self._ready = False               # take-off would be accepted (for `wait ready`)
        self._steps = 0                   # completed steps (for `wait`: after the lines before)
        self._script_failed = False       # a scripted `wait` timed out: exit code 1
        self._interrupts = 0
        signal.signal(signal.SIGINT, self._on_sigint)
        self._tty = use_terminal and sys.stdin is not None and sys.stdin.isatty()
        # terminal thread -> executor: ('request', code) | ('quit', '') | ('land_quit', '')
        # | ('say', text), handled in order at the next step
        self._lines: queue.SimpleQueue[tuple[str, object]] = queue.SimpleQueue()
        self._print_lock = threading.Lock()
        self._snapshot = (st.IDLE, st.name_of(st.IDLE), False)
        self._waiting_prompt: str | None = None   # what the terminal thread shows now
        self._last_step_now = 0.0
        self._say(f'{NODE_NAME}: state 0 idle; ' + (
            'type help for the states' if use_terminal else 'terminal off'))
        if use_terminal:
            threading.Thread(target=self._terminal, name='terminal', daemon=True).start()

    # ------------------------------------------------------------- terminal

    def _prompt(self) -> str:
        code, name, _ = self._snapshot
        return term.prompt(code, name)

    def _say(self, text: str) -> None:
        """One line on stdout (on a TTY, over the prompt, which is redrawn with the state now)."""
        with self._print_lock:
            if self._tty and self._waiting_prompt is not None:
                self._waiting_prompt = self._prompt()
                sys.stdout.write('\r\033[K' + text + '\n' + self._waiting_prompt)
            else:
                sys.stdout.write(text + '\n')
            sys.stdout.flush()

    def _redraw_prompt(self) -> None:
        """On a TTY, show the prompt again if the state in it is no longer the state."""
        with self._print_lock:
            if not self._tty or self._waiting_prompt is None:
                return
            current = self._prompt()
            if current != self._waiting_prompt:
                self._waiting_prompt = current
                sys.stdout.write('\r\033[K' + current)
                sys.stdout.flush()

    def _input(self, text: str) -> str:
        """``input`` with ``text`` remembered for :meth:`_say` (TTY only)."""
        self._waiting_prompt = text
        try:
            return input(text)
        finally:
            self._waiting_prompt = None

    def _terminal(self) -> None:
        """Read stdin (thread): parse, sleep here, hand the rest to the executor thread."""
        stream = sys.stdin
        try:
            stream.reconfigure(errors='replace')     # type: ignore[union-attr]
        except (AttributeError, ValueError):
            pass
        eof = False
        while True:
            try:
                if self._tty:
                    line = self._input(self._prompt())
                    eof = False
                else:
                    line = stream.readline() if stream is not None else ''
                    if line == '':
                        self._lines.put(('closed', ''))
                        return
            except EOFError:                # Ctrl-D on a terminal: quit
                if eof:                     # twice in a row: the terminal is gone
                    self._lines.put(('closed', ''))
                    return
                eof, line = True, 'q'
            except (OSError, ValueError, UnicodeDecodeError) as error:
                self._lines.put(('say', f'stdin unreadable ({error}): terminal stopped, the '
                                 'node keeps running'))
                return
            command = term.parse_line(line)
            if isinstance(command, term.Sleep):
                self._sleep(command.seconds)
            elif isinstance(command, term.Wait):
                self._wait(command)
            elif isinstance(command, term.Error):
                self._lines.put(('say', f'input error: {command.message}'))
            elif isinstance(command, term.Help):
                self._lines.put(('say', st.table_text()))
            elif isinstance(command, term.Quit):
                if not self._snapshot[2]:
                    self._lines.put(('quit', ''))
                elif not self._tty:
                    self._lines.put(('land_quit', ''))
                elif term.confirmed(self._ask(term.QUIT_QUESTION)):
                    self._lines.put(('land_quit', ''))
                else:
                    self._lines.put(('say', 'not quitting'))
            elif isinstance(command, term.Request):
                self._lines.put(('request', command.code))

    def _node_time_left(self, seconds: float):
        """A function: seconds of node time left of ``seconds`` from now (0 when over).

        Node time is simulated time under ``use_sim_time``; the wait also ends
        after ``WALL_TIME_LIMIT_FACTOR`` times its length in wall time (plus 10 s),
        so a stopped simulation cannot hang the terminal.
        """
        start = [self._now()]                   # 0 until the first /clock (use_sim_time)
        wall_end = time.monotonic() + WALL_TIME_LIMIT_FACTOR * seconds + 10.0

        def left() -> float:
            now = self._now()
            if start[0] == 0.0:                 # simulated time has not begun: count from
                start[0] = now                  # its first reading
            if time.monotonic() >= wall_end:
                return 0.0
            if now == 0.0:
                return seconds
            return max(0.0, seconds - (now - start[0]))
        return left

    def _sleep(self, seconds: float) -> None:
        """A script's ``sleep``: ``seconds`` of node time."""
        left = self._node_time_left(seconds)
        while (remaining := left()) > 0.0:
            time.sleep(min(0.01, remaining))

    def _wait(self, command: term.Wait) -> None:
        """Block the terminal thread until the state (or take-off readiness) is reached."""
        what = 'take-off readiness' if command.state is None else f'state {command.state}'
        left = self._node_time_left(command.timeout)
        marker = threading.Event()            # the lines before this one are handled first,
        self._lines.put(('mark', marker))     # and a step has run after them (the snapshot)
        marker.wait(timeout=min(5.0, command.timeout))
        steps = self._steps
        while self._steps == steps and left() > 0.0:
            time.sleep(0.01)
        while left() > 0.0:
            if (self._ready if command.state is None else self._snapshot[0] == command.state):
                return
            time.sleep(0.05)
        self._script_failed = self._script_failed or not self._tty
        self._lines.put(('say', f'wait for {what} timed out after {command.timeout:g} s'))

    def _ask(self, question: str) -> str:
        try:
            return self._input(question)
        except EOFError:
            return ''

    def _drain_terminal(self, now: float) -> None:
        while True:
            try:
                item = self._lines.get_nowait()
            except queue.Empty:
                return
            kind, value = item
            if kind == 'mark' and isinstance(value, threading.Event):
                value.set()
            elif kind == 'say':
                self._say(str(value))
            elif kind == 'closed':
                self._say(f'stdin closed: staying in state {self.machine.state} '
                          f'{st.name_of(self.machine.state)} (stop the node with Ctrl-C or '
                          'SIGINT)')
            elif kind == 'quit' and not self.machine.vehicle_airborne():
                self._say('quitting')
                self._quitting = True
                return
            elif kind in ('quit', 'land_quit'):
                self._quit_after_landing = True
                self._request(st.LAND, 'terminal', now)
                self._say('quitting after touchdown')
            elif kind == 'request' and isinstance(value, int):
                self._request(value, 'terminal', now)

    # --------------------------------------------------------------- inputs

    def _now(self) -> float:
        return self.get_clock().now().nanoseconds * 1e-9

    def _load_waypoints(self) -> None:
        path = Path(os.path.expanduser(self.waypoint_file))
        try:
            text = path.read_text(encoding='utf-8')
        except OSError as error:
            raise ValueError(f'waypoint_file {path}: {error.strerror}') from None
        try:
            points, speed, dwell = parse_waypoints(text)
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
        _, message = self.machine.request(code, source, now)
        self._say(message)

    def fsm_command_callback(self, msg: FsmCommand) -> None:
        """A state request from a topic (99: stepped at once, so KILL goes out now)."""
        self._request(int(msg.state), msg.source or '/gs/fsm/command', self._now())
        if msg.state == st.KILL:
            self.step_callback()

    def external_callback(self, msg: TrajectorySetpoint) -> None:
        """An external setpoint (state 20); refusals reported, repeated ones every 2 s."""
        now = self._now()
        ok, message = self.machine.on_external_setpoint(now, setpoint_from_msg(msg))
        if not ok:
            last, when = self._refusal
            if message != last or time.monotonic() - when >= REFUSAL_REPEAT_S:
                self._say(message)
                self._refusal = (message, time.monotonic())

    def phone_callback(self, msg: PhoneCommand) -> None:
        """A phone command: buttons, or velocity in {C} for state 17."""
        now = self._now()
        self._phone_clients[msg.client_id] = now
        command = PhoneInput(int(msg.mode), _vector(msg.velocity), float(msg.yaw),
                             float(msg.yaw_rate), bool(msg.yaw_lock), msg.client_id,
                             int(msg.seq))
        _, message = self.machine.on_phone(now, command)
        if message:
            self._say(message)

    def sim_status_callback(self, msg: SimStatus) -> None:
        """The simulator's speed (``require_sim_at_speed``): take-off waits for it."""
        self._sim_status = (self._now(), bool(msg.at_speed), float(msg.real_time_factor))

    def _check_graph_speed(self, now: float) -> None:
        """Feed the machine whether the graph runs at speed; say it when that changes."""
        status = self._sim_status
        fresh = status is not None and now - status[0] <= SIM_STATUS_TIMEOUT_S
        at_speed = fresh and status[1]
        self.machine.on_graph_speed(at_speed)
        if self.machine.state != st.IDLE or self.machine.vehicle_airborne():
            return                          # it matters for take-off only: say it on the ground
        if at_speed != self._at_speed_said:
            self._at_speed_said = at_speed
            if at_speed:
                self._say(f'graph: at speed (x{status[2]:.2f} real time, every control period '
                          'of the last 2 s complete)')
            else:
                self._say('graph: not at speed yet ' + (
                    '(no /sim/status)' if not fresh else
                    '(the simulator counts missed control periods in the last 2 s)')
                    + ': take-off waits')

    def estimator_callback(self, msg: EstimatorState) -> None:
        """Velocity (NED), attitude, yaw and health of the estimate (used at most at 50 Hz)."""
        now = self._now()
        ok = estimator_ready_for_takeoff(msg.initialized, msg.status)
        if ok == self._estimator_ok and now - self._estimator_used < ESTIMATOR_PERIOD_S:
            return
        self._estimator_used = now
        q = quaternion_to_np(msg.attitude)
        if ok != self._estimator_ok:
            self._estimator_ok = ok
            self._say('vehicle: estimator healthy (aided by Vicon/GPS velocity)' if ok else
                      f'vehicle: estimator not ready (initialized {bool(msg.initialized)}, '
                      f'status {msg.status}; take-off needs {EstimatorState.STATUS_OK}, '
                      'OK = aided by Vicon/GPS velocity): take-off refused')
        if float(q @ q) > 0.5:
            self.machine.on_vehicle(now, velocity_ned=vector3_to_np(msg.velocity_world),
                                    yaw=yaw_of_quaternion(q), attitude=tuple(q),
                                    estimator_ok=ok)
        else:
            self.machine.on_vehicle(now, estimator_ok=False)

    def pose_callback(self, data: bytes) -> None:
        """Keep the latest serialized mocap pose and when it came (used at the next step)."""
        self._pose_raw = (data, self._now())

    def _use_pose(self) -> None:
        """The latest mocap pose (map ENU / base_link FLU) -> NED position and yaw."""
        if self._pose_raw is None:
            return
        data, now = self._pose_raw
        self._pose_raw = None
        msg = deserialize_message(data, PoseStamped)
        p = msg.pose.position
        position = enu_to_ned((p.x, p.y, p.z))
        try:
            q = q_enu_flu_to_q_ned_frd(quaternion_to_np(msg.pose.orientation))
            yaw: float | None = yaw_of_quaternion(q)
        except ValueError:
            yaw = None
        self.machine.on_vehicle(now, position_ned=position, yaw=yaw)
        self._pose_t = now
        if self._pose_stale:
            self._pose_stale = False
            self._say('vehicle: mocap pose received')

    def status_callback(self, msg: ControllerStatus) -> None:
        """Armed and landed from the controller."""
        if not self._status_seen:
            self._status_seen = True
            self._say(f'vehicle: controller status received (armed {bool(msg.armed)}, '
                      f'landed {bool(msg.landed)})')
        self.machine.on_vehicle(self._now(), armed=bool(msg.armed), landed=bool(msg.landed))

    # -------------------------------------------------------------- outputs

    def step_callback(self) -> None:
        """The FSM step: terminal input, phone presence, setpoint, commands, state."""
        now = self._now()
        self._use_pose()
        self._drain_terminal(now)
        if self._pose_t is not None and not self._pose_stale and \
                now - self._pose_t > self._pose_timeout:
            self._pose_stale = True
            self._say(f'vehicle: no mocap pose for {self._pose_timeout:g} s')
        for client, seen in list(self._phone_clients.items()):
            if now - seen > self.phone_disconnect_timeout:
                del self._phone_clients[client]
                _, message = self.machine.on_phone_disconnected(now, client)
                if message:
                    self._say(message)
        if self._require_speed:
            self._check_graph_speed(now)
        out = self.machine.step(now)
        self._last_output, self._last_step_now = out, now
        self._snapshot = (out.state, out.name, self.machine.vehicle_airborne())
        self._ready = self.machine.takeoff_ready(now)
        self._steps += 1                    # the snapshot now reflects every handled line
        stamp_ns = self.get_clock().now().nanoseconds
        for command in out.commands:
            self.command_pub.publish(VehicleCommand(command=COMMAND_CODES[command],
                                                    source=NODE_NAME))
            self.get_logger().debug(f'sent {command}')
        if out.setpoint is not None:
            self.setpoint_pub.publish(self._setpoint_encoder.encode(out.setpoint, stamp_ns))
        for notice in out.notices:
            self._say(notice)
        if out.changed:
            self._publish_state(out)
        self._redraw_prompt()
        if self._quit_after_landing and out.state == st.IDLE and \
                not self.machine.vehicle_airborne():
            self._say('landed: quitting')
            self._quitting = True
        if self._interrupts and not self._quit_after_landing:
            if self.machine.vehicle_airborne():
                self._quit_after_landing = True
                self._request(st.LAND, 'Ctrl-C', now)
                self._say('Ctrl-C: landing first, then quitting (Ctrl-C again: quit now)')
            else:
                self._quitting = True
        if self._quitting:
            self._publish_state(out)
            # Stop the node from here: run_node exits with exit_code after a clean
            # teardown (raising SystemExit in a callback would be logged as an error).
            self.exit_code = 1 if self._script_failed else 0
            self.context.try_shutdown()

    def _on_sigint(self, signum, frame) -> None:
        """First SIGINT: land if airborne, then quit (see step); the second quits at once."""
        self._interrupts += 1
        if self._interrupts > 1 or self._last_output is None:
            raise KeyboardInterrupt

    def state_callback(self) -> None:
        """The 1 Hz repeat of /gs/fsm/state."""
        if self._last_output is not None:
            self._publish_state(self._last_output)

    def _publish_state(self, out: FsmOutput) -> None:
        msg = FsmState(state=out.state, name=out.name, accepted_from=out.accepted_from,
                       previous_state=out.previous_state,
                       time_in_state=float(out.time_in_state + self._now()
                                           - self._last_step_now),
                       message=out.message)
        msg.header.stamp = self.get_clock().now().to_msg()
        self.state_pub.publish(msg)


def _usage() -> str:
    lines = [(__doc__ or '').strip(), '', 'Parameters:']
    for spec in PARAMETERS:
        lines.append(f'  {spec.name} (default {default_value(spec)}, range '
                     f'{spec.low:g}..{spec.high:g}): {spec.description}')
    lines += ['  waypoint_file (default ""): YAML waypoints of state 5',
              '  setpoint_rate (default 50.0, 5..200): [Hz]',
              '  state_rate (default 1.0, 0.1..50): [Hz]',
              '  phone_disconnect_timeout (default 2.0, 0.1..60): [s]',
              '  terminal (default true): read commands from stdin',
              '', 'States:', st.table_text()]
    return '\n'.join(lines)


NODE_CLASS = GroundStationFsmNode  # the class a process group (vaa_launch.ros_container) builds


def main(args=None) -> None:
    """Run the node until SIGINT or ``q``; ``--help`` prints the usage; exit 2 on bad params."""
    argv = list(sys.argv[1:] if args is None else args)
    ros_index = argv.index('--ros-args') if '--ros-args' in argv else len(argv)
    own = argv[:ros_index]
    if any(a in ('-h', '--help') for a in own):
        print(_usage())
        return
    if own:
        print(f'{NODE_NAME}: unknown argument {own[0]!r} (see --help; parameters go after '
              '--ros-args)', file=sys.stderr)
        raise SystemExit(2)
    try:
        run_node(GroundStationFsmNode, NODE_NAME, args, config_errors=(ValueError,))
    except SystemExit as done:
        if done.code not in (0, None):
            raise


if __name__ == '__main__':
    main()
