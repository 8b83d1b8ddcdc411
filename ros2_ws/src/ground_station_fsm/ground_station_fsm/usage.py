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

from typing import Any

from ground_station_fsm import states as st
from ground_station_fsm.machine import parameter_rows

NODE_NAME = 'ground_station_fsm'

#: the node's own parameters besides the machine's: (name, default, text, low, high)
NODE_PARAMETERS: tuple[tuple[str, Any, str, float | None, float | None], ...] = (
    ('waypoint_file', '', 'YAML waypoints of state 5 (re-read at each request of 5)',
     None, None),
    ('setpoint_rate', 50.0, '[Hz] /gs/setpoint rate and FSM step rate', 5.0, 200.0),
    ('state_rate', 1.0, '[Hz] /gs/fsm/state repeat rate (also on every change)', 0.1, 50.0),
    ('phone_disconnect_timeout', 2.0,
     '[s] no PhoneCommand at all for this long = phone disconnected', 0.1, 60.0),
    ('terminal', True, 'read commands from stdin', None, None),
    ('require_sim_at_speed', False, 'take-off waits for /sim/status at_speed (a simulated graph '
     'whose last 2 s of control periods were all complete)', None, None),
    ('wait_for_recorder', '', 'a bag recorder node name (start.sh --record: rosbag2_recorder); '
     'take-off waits until a node whose name contains it subscribes /gs/fsm/state and '
     '/gs/mocap/pose, so the FSM and the vehicle are heard; empty: no wait', None, None),
)


def _yaml_text(value: Any) -> str:
    """A default as it is written in a parameter file: true/false, "" for empty text."""
    if isinstance(value, bool):
        return 'true' if value else 'false'
    return '""' if value == '' else str(value)


def usage_text() -> str:
    """What ``ground_station_fsm --help`` prints: this module's text, parameters, states."""
    lines = [(__doc__ or '').strip(), '', 'Parameters:']
    for name, default, text, low, high in parameter_rows():
        lines.append(f'  {name} (default {default}, range {low:g}..{high:g}): {text}')
    for name, default, text, low, high in NODE_PARAMETERS:
        span = f', {low:g}..{high:g}' if low is not None and high is not None else ''
        lines.append(f'  {name} (default {_yaml_text(default)}{span}): {text}')
    lines += ['', 'States:', st.table_text()]
    return '\n'.join(lines)
