"""The ground station's finite state machine (pure: no ROS, no clock reads, no I/O).

Inputs arrive through ``on_*`` methods and ``request``; ``step(now)`` (50 Hz
in the node) returns the setpoint to send, the vehicle commands and the
state. Times are seconds on the caller's clock. The rules:

* A code that is not in :data:`ground_station_fsm.states.TABLE` (or not in
  0-99) is refused with a message listing the defined codes; the state does
  not change. Every refusal states its reason.
* ``99`` is accepted from any state and wins over everything: the next step
  sends ``kill`` and the one after goes to ``0``; ``kill`` is repeated
  every 0.2 s for ``kill_repeat_time`` (1 s) unless ``1`` is requested.
  Phone buttons cannot leave 0 (they only ask for 2 or 3).
* ``3`` is accepted from any state: brake, descend at ``land_speed`` at the
  current x, y; once the controller has reported ``landed`` for
  ``touchdown_time`` s below ``landed_altitude``, send ``disarm`` (every
  ``disarm_retry_period`` s) until it reports disarmed, then ``0``. From
  the ground (disarmed) it goes to ``0`` at once.
* ``0`` is refused while the vehicle is airborne (armed and not landed);
  otherwise it disarms (when armed on the ground) and publishes no setpoint.
* ``1`` needs a fresh pose and a healthy estimator (the controller refuses
  ARM otherwise): it sends ``arm`` every ``arm_retry_period`` s while
  holding the ground position, gives up after ``arm_timeout`` s (back to
  0, saying so), then climbs at ``climb_speed`` to the hover height and
  goes to ``2`` by itself once the altitude is within
  ``takeoff_tolerance`` (or ``takeoff_timeout`` s after the climb ended,
  saying it did not get there). From the air it climbs from where it is.
* Every other state needs the vehicle airborne (armed, not landed, and the
  machine not in 0 or 99); otherwise it is refused ("take off with 1").
  Requesting the current state is accepted and changes nothing.
* Trajectory states go to ``2`` by themselves when done, saying so. If the
  controller reports disarmed in a flying state, the machine goes to 0.
* ``20`` is refused until an external setpoint arrived within
  ``external_timeout``; external setpoints with mode 0, an unknown
  mode/frame/yaw mode or a NaN/Inf in a used field are refused with the
  reason. In 20 they are converted to FRAME_WORLD and forwarded through the
  geofence; when none came for ``external_timeout`` s the machine holds
  position (staying in 20, saying so) and resumes when they return.
* ``17`` drives velocity setpoints (FRAME_WORLD, from the phone's {C}
  velocity and the vehicle's yaw; changes slewed at ``velocity_slew``) with
  the phone's yaw (slewed at ``yaw_rate_max``), yaw rate or yaw lock; the
  phone's POSITION mode holds position; no phone command for
  ``phone_timeout`` s holds position (staying in 17); HOVER / LAND buttons
  request 2 / 3 (once per press); a phone disconnect in 17 goes to 2,
  which stays until told otherwise.

Setpoints: every flying state sends FRAME_WORLD setpoints with an explicit
yaw (YAW_ANGLE, or YAW_RATE from the phone/external input), after the
geofence. Continuity across transitions is the trajectory generator's
(:mod:`ground_station_fsm.trajectories`): a new state starts from the
last setpoint sent (or the measured position if that one was velocity
only) and its velocity.
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Mapping, Sequence

import numpy as np
from numpy.typing import ArrayLike

from ground_station_fsm import states as st
from ground_station_fsm.geofence import Geofence, GeofenceParams
from ground_station_fsm.trajectories import (
    FRAME_BODY,
    FRAME_HEADING,
    FRAME_WORLD,
    FRAMES,
    MODE_NOT_SET,
    MODE_VELOCITY,
    MODES,
    YAW_ANGLE,
    YAW_HOLD,
    YAW_MODES,
    YAW_RATE,
    Chain,
    Planner,
    Setpoint,
    TrajectoryParams,
    Vec3,
    Waypoint,
    rotate_body,
    rotate_z,
    vec3,
    wrap_angle,
)
from vaa_common import codes

_PHONE = codes.PhoneCommand
PHONE_NONE, PHONE_VELOCITY = _PHONE.MODE_NONE, _PHONE.MODE_VELOCITY
PHONE_POSITION = _PHONE.MODE_POSITION
PHONE_HOVER, PHONE_LAND = _PHONE.MODE_HOVER, _PHONE.MODE_LAND
COMMANDS = ('arm', 'disarm', 'kill')
KILL_REPEAT_PERIOD = 0.2   # [s]
#: vaa_msgs/EstimatorState status values (the message is not imported by this pure module)
ESTIMATOR_STATUS_OK = codes.EstimatorState.STATUS_OK
ESTIMATOR_STATUS_DEGRADED = codes.EstimatorState.STATUS_DEGRADED


def estimator_ready_for_takeoff(initialized: bool, status: int) -> bool:
    """Take-off needs the estimate aided by Vicon/GPS velocity (status OK).

    DEGRADED (Filter 1 alone, no velocity aiding) is flyable once airborne but
    not a start: the automatic modes hold position on the aided estimate, and
    the controller refuses ARM without it.
    """
    return bool(initialized) and int(status) == ESTIMATOR_STATUS_OK


@dataclasses.dataclass(frozen=True)
class PhoneInput:
    """A vaa_msgs/PhoneCommand: velocity [m/s] in {C}, yaw [rad], yaw rate [rad/s]."""

    mode: int
    velocity: Vec3 = (0.0, 0.0, 0.0)
    yaw: float = 0.0
    yaw_rate: float = 0.0
    yaw_lock: bool = False
    client_id: str = ''
    seq: int = 0


@dataclasses.dataclass(frozen=True)
class FsmParams:
    """Timeouts [s], speeds and the trajectory and geofence parameters."""

    trajectory: TrajectoryParams = dataclasses.field(default_factory=TrajectoryParams)
    fence: GeofenceParams = dataclasses.field(default_factory=GeofenceParams)
    arm_retry_period: float = 0.5      # [s] ARM repeated until armed
    arm_timeout: float = 5.0           # [s] take-off abandoned when still disarmed
    disarm_retry_period: float = 0.5   # [s] DISARM repeated until disarmed
    touchdown_time: float = 1.0        # [s] "landed" this long before DISARM
    landed_altitude: float = 0.2       # [m] and the measured altitude below this
    takeoff_tolerance: float = 0.15    # [m] hover height reached
    takeoff_timeout: float = 10.0      # [s] after the climb: hover anyway
    external_timeout: float = 0.5      # [s] external setpoints fresh / hold
    phone_timeout: float = 0.5         # [s] phone commands fresh / hold
    pose_timeout: float = 0.5          # [s] the mocap pose is fresh
    estimator_timeout: float = 0.5     # [s] the estimator state is fresh
    kill_repeat_time: float = 1.0      # [s] KILL repeated this long
    yaw_rate_max: float = 1.0          # [rad/s] yaw slew and yaw-rate limit
    velocity_slew: float = 2.0         # [m/s^2] phone velocity changes

    def __post_init__(self) -> None:
        """Refuse non-positive times and limits (ValueError naming the field)."""
        for f in dataclasses.fields(self):
            if f.name in ('trajectory', 'fence'):
                continue
            value = getattr(self, f.name)
            if not (math.isfinite(value) and value > 0):
                raise ValueError(f'fsm parameter {f.name} = {value} must be positive')
        if self.trajectory.brake_accel < 1.5 * self.fence.edge_decel:
            raise ValueError(f'brake_accel ({self.trajectory.brake_accel:g}) must be at least '
                             f'1.5 x fence_edge_decel ({self.fence.edge_decel:g}) so that '
                             'braking from the speed allowed near a face stops inside')


@dataclasses.dataclass(frozen=True)
class ParamSpec:
    """A node parameter: flat name, where it goes, range and meaning."""

    name: str
    group: str        # 'fsm', 'trajectory' or 'fence'
    field: str
    low: float
    high: float
    description: str


def _specs() -> tuple[ParamSpec, ...]:
    rows = [
        ('hover_height', 'trajectory', 'hover_height', 0.2, 10.0, '[m] take-off/hover altitude'),
        ('climb_speed', 'trajectory', 'climb_speed', 0.05, 3.0, '[m/s] take-off climb'),
        ('land_speed', 'trajectory', 'land_speed', 0.05, 3.0, '[m/s] landing descent'),
        ('cruise_speed', 'trajectory', 'cruise_speed', 0.05, 3.0, '[m/s] lines, waypoints'),
        ('accel', 'trajectory', 'accel', 0.1, 10.0, '[m/s^2] ramps of lines and steps'),
        ('brake_accel', 'trajectory', 'brake_accel', 0.1, 10.0,
         '[m/s^2] deceleration when a state starts'),
        ('dwell', 'trajectory', 'dwell', 0.0, 60.0, '[s] wait at each waypoint'),
        ('corner_dwell', 'trajectory', 'corner_dwell', 0.0, 60.0,
         '[s] wait at rectangle corners, shuttle ends'),
        ('compass_radius', 'trajectory', 'compass_radius', 0.1, 10.0,
         '[m] N/E/S/W waypoints from the origin (state 4)'),
        ('figure8_x', 'trajectory', 'figure8_x', 0.1, 10.0, '[m] figure-eight half length'),
        ('figure8_y', 'trajectory', 'figure8_y', 0.05, 10.0, '[m] figure-eight half width'),
        ('figure8_period', 'trajectory', 'figure8_period', 2.0, 120.0,
         '[s] one figure-eight'),
        ('curve_cycles', 'trajectory', 'curve_cycles', 1, 100,
         '[-] figure-eight and circle repetitions'),
        ('curve_ramp', 'trajectory', 'curve_ramp', 0.1, 30.0,
         '[s] phase ramp at both ends of the curves'),
        ('circle_radius', 'trajectory', 'circle_radius', 0.1, 10.0, '[m] circle radius'),
        ('circle_period', 'trajectory', 'circle_period', 2.0, 120.0, '[s] one circle'),
        ('rectangle_x', 'trajectory', 'rectangle_x', 0.1, 10.0, '[m] rectangle side along x'),
        ('rectangle_y', 'trajectory', 'rectangle_y', 0.1, 10.0, '[m] rectangle side along y'),
        ('rectangle_speed', 'trajectory', 'rectangle_speed', 0.05, 3.0,
         '[m/s] rectangle sides'),
        ('shuttle_length', 'trajectory', 'shuttle_length', 0.2, 20.0,
         '[m] shuttle end to end'),
        ('shuttle_speed', 'trajectory', 'shuttle_speed', 0.05, 3.0,
         '[m/s] constant-speed shuttle legs'),
        ('shuttle_cycles', 'trajectory', 'shuttle_cycles', 1, 100,
         '[-] shuttles across and back'),
        ('step_speed', 'trajectory', 'step_speed', 0.05, 3.0, '[m/s] velocity-step amplitude'),
        ('step_time', 'trajectory', 'step_time', 0.1, 30.0, '[s] each velocity step held'),
        ('waypoint_yaw_rate', 'trajectory', 'yaw_rate', 0.05, 5.0,
         '[rad/s] turns at waypoints'),
        ('fit_margin', 'trajectory', 'fit_margin', 0.0, 1.0,
         '[m] patterns kept this far inside the fence'),
        ('fence_x', 'fence', 'x_max', 0.1, 100.0, '[m] geofence: -this <= x (north) <= this'),
        ('fence_y', 'fence', 'y_max', 0.1, 100.0, '[m] geofence: -this <= y (east) <= this'),
        ('fence_altitude_min', 'fence', 'altitude_min', 0.0, 100.0,
         '[m] geofence lowest altitude (the floor)'),
        ('fence_altitude_max', 'fence', 'altitude_max', 0.1, 100.0,
         '[m] geofence highest altitude'),
        ('fence_v_xy', 'fence', 'v_xy_max', 0.05, 20.0, '[m/s] horizontal speed limit'),
        ('fence_v_z', 'fence', 'v_z_max', 0.05, 10.0, '[m/s] vertical speed limit'),
        ('fence_edge_decel', 'fence', 'edge_decel', 0.05, 10.0,
         '[m/s^2] velocity mode: speed towards a face <= sqrt(2 x this x distance)'),
        ('fence_accel', 'fence', 'accel_max', 0.1, 50.0,
         '[m/s^2] acceleration feed-forward limit'),
        ('arm_retry_period', 'fsm', 'arm_retry_period', 0.05, 10.0, '[s] ARM repeated'),
        ('arm_timeout', 'fsm', 'arm_timeout', 0.1, 60.0, '[s] take-off abandoned if not armed'),
        ('disarm_retry_period', 'fsm', 'disarm_retry_period', 0.05, 10.0,
         '[s] DISARM repeated'),
        ('touchdown_time', 'fsm', 'touchdown_time', 0.05, 10.0,
         '[s] landed this long before DISARM'),
        ('landed_altitude', 'fsm', 'landed_altitude', 0.01, 2.0,
         '[m] DISARM only below this altitude'),
        ('takeoff_tolerance', 'fsm', 'takeoff_tolerance', 0.01, 1.0,
         '[m] hover height reached'),
        ('takeoff_timeout', 'fsm', 'takeoff_timeout', 0.1, 120.0,
         '[s] after the climb: hover anyway'),
        ('external_timeout', 'fsm', 'external_timeout', 0.05, 10.0,
         '[s] external setpoints older than this: hold'),
        ('phone_timeout', 'fsm', 'phone_timeout', 0.05, 10.0,
         '[s] phone commands older than this: hold'),
        ('pose_timeout', 'fsm', 'pose_timeout', 0.05, 10.0, '[s] mocap pose freshness'),
        ('estimator_timeout', 'fsm', 'estimator_timeout', 0.05, 10.0,
         '[s] estimator state freshness'),
        ('kill_repeat_time', 'fsm', 'kill_repeat_time', 0.05, 10.0, '[s] KILL repeated'),
        ('yaw_rate_max', 'fsm', 'yaw_rate_max', 0.05, 10.0, '[rad/s] yaw slew/rate limit'),
        ('velocity_slew', 'fsm', 'velocity_slew', 0.1, 20.0,
         '[m/s^2] phone velocity change limit'),
    ]
    return tuple(ParamSpec(*row) for row in rows)


#: The node's FSM parameters (flat names), with ranges and meaning.
PARAMETERS: tuple[ParamSpec, ...] = _specs()


def default_value(spec: ParamSpec) -> float | int:
    """The default of a parameter (from the dataclass defaults)."""
    source = {'fsm': FsmParams(), 'trajectory': TrajectoryParams(),
              'fence': GeofenceParams()}[spec.group]
    return getattr(source, spec.field)


def parameter_rows() -> tuple[tuple[str, float | int, str, float, float], ...]:
    """:data:`PARAMETERS` as rows (name, default, description, low, high) for declaring."""
    return tuple((s.name, default_value(s), s.description, s.low, s.high) for s in PARAMETERS)


def params_from_values(values: Mapping[str, float]) -> FsmParams:
    """Build :class:`FsmParams` from flat parameter values (missing ones: defaults).

    Raises:
        ValueError: an unknown name, a value out of its range, or an
            inconsistent combination (the message names it).
    """
    by_name = {s.name: s for s in PARAMETERS}
    unknown = set(values) - set(by_name)
    if unknown:
        raise ValueError(f'unknown parameter(s): {", ".join(sorted(unknown))}')
    groups: dict[str, dict[str, float]] = {'fsm': {}, 'trajectory': {}, 'fence': {}}
    for name, value in values.items():
        spec = by_name[name]
        if not spec.low <= value <= spec.high:
            raise ValueError(f'{name} = {value} is outside [{spec.low:g}, {spec.high:g}]')
        groups[spec.group][spec.field] = value
    return FsmParams(trajectory=TrajectoryParams(**groups['trajectory']),
                     fence=GeofenceParams(**groups['fence']), **groups['fsm'])


@dataclasses.dataclass(frozen=True)
class FsmOutput:
    """What one step produced."""

    setpoint: Setpoint | None      # FRAME_WORLD, fenced; None = publish nothing
    commands: tuple[str, ...]      # 'arm' | 'disarm' | 'kill', to send now
    state: int
    name: str
    previous_state: int
    accepted_from: str
    time_in_state: float           # [s]
    message: str                   # last refusal or notice
    changed: bool                  # the state changed since the previous step
    notices: tuple[str, ...] = ()  # events of this step (auto transitions, holds, fence)
    fence: tuple[str, ...] = ()    # what the geofence limited in this setpoint


def validate_setpoint(sp: Setpoint) -> str | None:
    """Why a TrajectorySetpoint must be refused, or None if it may be used."""
    if sp.mode == MODE_NOT_SET:
        return ('mode 0 (not set): set mode 1 (position), 2 (velocity) or 3 (position + '
                'velocity feed-forward)')
    if sp.mode not in MODES:
        return f'mode {sp.mode} unknown: use 1 (position), 2 (velocity) or 3 (both)'
    if sp.frame not in FRAMES:
        return f'frame {sp.frame} unknown: use 0 (world NED), 1 (heading), 2 (body FRD)'
    if sp.yaw_mode not in YAW_MODES:
        return f'yaw_mode {sp.yaw_mode} unknown: use 0 (hold), 1 (angle), 2 (rate)'
    used: list[tuple[str, Sequence[float]]] = [('acceleration', sp.acceleration)]
    if sp.uses_position:
        used.append(('position', sp.position))
    if sp.uses_velocity:
        used.append(('velocity', sp.velocity))
    if sp.yaw_mode == YAW_ANGLE:
        used.append(('yaw', (sp.yaw,)))
    if sp.yaw_mode == YAW_RATE:
        used.append(('yaw_rate', (sp.yaw_rate,)))
    for name, values in used:
        if not all(math.isfinite(v) for v in values):
            return f'{name} is not finite (NaN or Inf)'
    return None


@dataclasses.dataclass
class _Vehicle:
    """What the machine knows about the vehicle (NED, SI)."""

    position_ned: np.ndarray | None = None     # [m] mocap
    position_t: float = -math.inf               # [s] node time of position_ned
    velocity_ned: np.ndarray = dataclasses.field(default_factory=lambda: np.zeros(3))  # [m/s]
    yaw: float | None = None
    attitude: tuple[float, float, float, float] | None = None
    armed: bool = False
    landed: bool = True
    landed_since: float | None = None
    estimator_ok: bool = False
    estimator_t: float = -math.inf
    #: the graph runs at speed (simulator: every control period of the last 2 s complete);
    #: None = not required (no simulator, or the node does not ask for it)
    graph_at_speed: bool | None = None
    #: the bag recorder hears the FSM and the vehicle (``start.sh --record``: the take-off is
    #: in the bag); None = not required
    recording: bool | None = None


class GroundStationFsm:
    """The integer-state machine; see the module docstring for the rules."""

    def __init__(self, params: FsmParams | None = None):
        """Start in 0 (idle), nothing known about the vehicle."""
        self.params = params or FsmParams()
        self.fence = Geofence(self.params.fence)
        self.planner = Planner(self.params.trajectory, self.fence.box, self.params.fence.accel_max)
        self.vehicle = _Vehicle()
        self.message = ''
        self._state, self._previous, self._from = st.IDLE, st.IDLE, 'start'
        self._t_entry: float | None = None
        self._last_key: tuple[int, float | None] | None = None
        self._last_step: float | None = None
        self._notices: list[str] = []
        self._ref: Setpoint | None = None
        self._traj: Chain | None = None
        self._traj_t0 = 0.0
        self._yaw_ref = 0.0
        self._hold_reason: str | None = None
        self._velocity_command_ned = np.zeros(3)
        self._armed_seen = False
        self._ground = np.zeros(3)
        self._arm_t = -math.inf
        self._disarm_t = -math.inf
        self._kill_sent = False
        self._kill_until = -math.inf
        self._kill_t = -math.inf
        self._external: tuple[float, Setpoint] | None = None
        self._phone: tuple[float, PhoneInput] | None = None
        self._phone_modes: dict[str, int] = {}
        self._phone_seq: dict[str, int] = {}
        self._last_clamped: tuple[str, ...] = ()
        self._waypoints: tuple[Waypoint, ...] = ()
        self._waypoint_speed: float | None = None
        self._waypoint_dwell: float | None = None

    # ----------------------------------------------------------------- inputs

    @property
    def state(self) -> int:
        """The current state code."""
        return self._state

    def vehicle_airborne(self) -> bool:
        """Whether the controller reports armed and not landed."""
        return self.vehicle.armed and not self.vehicle.landed

    def on_vehicle(self, now: float, position_ned: ArrayLike | None = None,
                   velocity_ned: ArrayLike | None = None, yaw: float | None = None,
                   armed: bool | None = None, landed: bool | None = None,
                   estimator_ok: bool | None = None,
                   attitude: Sequence[float] | None = None) -> None:
        """Update what is known about the vehicle; arguments left None are unchanged.

        ``position_ned`` [m] (mocap), ``velocity_ned`` [m/s], ``yaw`` [rad],
        ``attitude`` FRD->NED ``(w, x, y, z)`` (for FRAME_BODY setpoints),
        ``armed``/``landed`` (ControllerStatus), ``estimator_ok``
        (initialised, healthy and aided by Vicon/GPS velocity: status OK).
        """
        vehicle = self.vehicle
        if position_ned is not None:
            position = np.array(vec3(position_ned))
            if np.all(np.isfinite(position)):
                vehicle.position_ned, vehicle.position_t = position, now
        if velocity_ned is not None:
            vel = np.array(vec3(velocity_ned))
            if np.all(np.isfinite(vel)):
                vehicle.velocity_ned = vel
        if yaw is not None and math.isfinite(yaw):
            vehicle.yaw = float(yaw)
        if attitude is not None and all(math.isfinite(c) for c in attitude):
            vehicle.attitude = tuple(float(c) for c in attitude)  # type: ignore[assignment]
        if armed is not None:
            vehicle.armed = bool(armed)
        if landed is not None:
            if landed and not vehicle.landed:
                vehicle.landed_since = now
            elif not landed:
                vehicle.landed_since = None
            elif vehicle.landed_since is None:
                vehicle.landed_since = now
            vehicle.landed = bool(landed)
        if estimator_ok is not None:
            vehicle.estimator_ok, vehicle.estimator_t = bool(estimator_ok), now

    def set_waypoints(self, points: Sequence[Waypoint], speed: float | None = None,
                      dwell: float | None = None) -> None:
        """The waypoints flown in state 5 (from the waypoint file)."""
        self._waypoints = tuple(points)
        self._waypoint_speed, self._waypoint_dwell = speed, dwell

    def on_external_setpoint(self, now: float, setpoint: Setpoint) -> tuple[bool, str]:
        """Store an external setpoint for state 20, or refuse it with the reason."""
        reason = validate_setpoint(setpoint)
        if reason is not None:
            self.message = f'external setpoint refused: {reason}'
            return False, self.message
        self._external = (now, setpoint)
        return True, ''

    def on_phone(self, now: float, command: PhoneInput) -> tuple[bool, str]:
        """A phone command: buttons become requests, velocity/position drive state 17."""
        values = (*command.velocity, command.yaw, command.yaw_rate)
        if not all(math.isfinite(v) for v in values):
            self.message = 'phone command refused: velocity, yaw or yaw_rate is not finite'
            return False, self.message
        if command.mode not in (PHONE_NONE, PHONE_VELOCITY, PHONE_POSITION, PHONE_HOVER,
                                PHONE_LAND):
            self.message = f'phone command refused: mode {command.mode} unknown'
            return False, self.message
        client = command.client_id
        last_seq = self._phone_seq.get(client)
        if last_seq is not None and last_seq - 1000 < command.seq <= last_seq:
            return False, ''       # a duplicate or late message: dropped silently
        self._phone_seq[client] = command.seq
        previous = self._phone_modes.get(client)
        self._phone_modes[client] = command.mode
        if command.mode in (PHONE_HOVER, PHONE_LAND):
            if previous == command.mode:
                return True, ''
            code = st.HOVER if command.mode == PHONE_HOVER else st.LAND
            return self.request(code, 'phone', now)
        if command.mode in (PHONE_VELOCITY, PHONE_POSITION):
            self._phone = (now, command)
        return True, ''

    def on_phone_disconnected(self, now: float, client_id: str | None = None
                              ) -> tuple[bool, str]:
        """The phone went away: in 17, hover (2) until told otherwise."""
        if client_id is not None:
            self._phone_modes.pop(client_id, None)
            self._phone_seq.pop(client_id, None)
        driving = self._phone[1].client_id if self._phone else None
        if client_id is None or client_id == driving:
            self._phone = None
        if self._state == st.PHONE and (client_id is None or client_id == driving
                                        or driving is None):
            self._enter(st.HOVER, 'phone', now,
                        'phone disconnected: hovering (2) until told otherwise')
            return True, self.message
        return False, ''

    # --------------------------------------------------------------- requests

    def request(self, code: int, source: str = '', now: float = 0.0) -> tuple[bool, str]:
        """Ask for state ``code``: (accepted, one-line message naming the reason)."""
        source = source or 'unknown'
        if self._t_entry is None:
            self._t_entry = now
        if isinstance(code, bool) or not isinstance(code, int | np.integer):
            return self._refuse(f'refused {code!r} ({source}): a state is an integer 0-99')
        code = int(code)
        row = st.info(code)
        if not 0 <= code <= 99:
            return self._refuse(f'refused {code} ({source}): state codes are 0-99')
        if row is None:
            return self._refuse(f'refused {code} ({source}): no state {code}; defined: '
                                f'{st.known_codes()} (type help)')
        label = f'{code} {row.name}'
        if code == st.KILL:
            self._enter(code, source, now, f'accepted {label} ({source}): KILL, motors off')
            return True, self.message
        if code == self._state:
            self.message = f'accepted {label} ({source}): already in it, nothing changes'
            return True, self.message
        if code == st.LAND:
            self._enter(code, source, now, f'accepted {label} ({source}): {row.description}')
            return True, self.message
        if code == st.IDLE:
            if self.vehicle_airborne():
                return self._refuse(f'refused {label} ({source}): airborne; land with 3 or '
                                    'stop the motors with 99')
            self._enter(code, source, now, f'accepted {label} ({source}): {row.description}')
            return True, self.message
        if row.needs_airborne and not self._flying():
            why = 'disarmed' if not self.vehicle.armed else (
                'landed' if self.vehicle.landed else f'in state {self._state}')
            return self._refuse(f'refused {label} ({source}): not airborne ({why}); take off '
                                'with 1 first')
        if not self._pose_fresh(now):
            return self._refuse(f'refused {label} ({source}): no fresh vehicle position '
                                f'(/gs/mocap/pose older than {self.params.pose_timeout:g} s)')
        if code == st.TAKEOFF:
            if not self._estimator_fresh(now):
                return self._refuse(f'refused {label} ({source}): the estimator is not '
                                    'initialised, healthy and aided by Vicon/GPS velocity '
                                    '(ARM would be refused)')
            if self.vehicle.graph_at_speed is False:
                return self._refuse(f'refused {label} ({source}): the graph is not running '
                                    'at speed yet (the simulator has not had 2 s of complete '
                                    'control periods; /sim/status)')
            if self.vehicle.recording is False:
                return self._refuse(f'refused {label} ({source}): the bag recorder does not '
                                    'hear the FSM and the vehicle yet (the take-off would be '
                                    'missing from the bag)')
            self._enter(code, source, now, f'accepted {label} ({source}): {row.description}')
            return True, self.message
        if code == st.EXTERNAL and not self._external_fresh(now):
            age = 'none received' if self._external is None else \
                f'last one {now - self._external[0]:.1f} s ago'
            return self._refuse(f'refused {label} ({source}): no fresh setpoint on '
                                f'/gs/setpoint/external ({age}); publish one first')
        if code == st.WAYPOINTS and not self._waypoints:
            return self._refuse(f'refused {label} ({source}): no waypoints loaded (parameter '
                                'waypoint_file)')
        note = self._enter(code, source, now, f'accepted {label} ({source}): '
                           f'{row.description}')
        if note:
            self.message += f' ({note})'
        return True, self.message

    def _refuse(self, message: str) -> tuple[bool, str]:
        self.message = message
        return False, message

    def takeoff_ready(self, now: float) -> bool:
        """Whether 1 (take off) would be accepted now (pose, estimator, idle on the ground)."""
        return (not self.vehicle_airborne() and self._pose_fresh(now)
                and self._estimator_fresh(now) and self.vehicle.graph_at_speed is not False
                and self.vehicle.recording is not False
                and self._state in (st.IDLE,))

    def on_graph_speed(self, at_speed: bool | None) -> None:
        """Whether the graph runs at speed (None: not required); take-off waits for True."""
        self.vehicle.graph_at_speed = None if at_speed is None else bool(at_speed)

    def on_recording(self, recording: bool | None) -> None:
        """Whether the bag recorder hears the graph (None: not required); take-off waits."""
        self.vehicle.recording = None if recording is None else bool(recording)

    def _pose_fresh(self, now: float) -> bool:
        vehicle = self.vehicle
        return vehicle.position_ned is not None and \
            now - vehicle.position_t <= self.params.pose_timeout

    def _estimator_fresh(self, now: float) -> bool:
        vehicle = self.vehicle
        return vehicle.estimator_ok and \
            now - vehicle.estimator_t <= self.params.estimator_timeout

    def _external_fresh(self, now: float) -> bool:
        return self._external is not None and \
            now - self._external[0] <= self.params.external_timeout

    def _flying(self) -> bool:
        return self._state not in (st.IDLE, st.KILL) and self.vehicle_airborne()

    # ------------------------------------------------------------ transitions

    def _position(self) -> np.ndarray:
        if self.vehicle.position_ned is not None:
            return self.vehicle.position_ned.copy()
        if self._ref is not None and self._ref.uses_position:
            return np.array(self._ref.position)
        return np.zeros(3)

    def _start(self) -> tuple[np.ndarray, np.ndarray, float]:
        """Position, velocity and yaw a new state starts from (the last setpoint sent)."""
        ref = self._ref
        if ref is not None and ref.uses_position:
            p0 = np.array(ref.position)
            v0 = np.array(ref.velocity) if ref.uses_velocity else np.zeros(3)
        elif ref is not None:
            p0, v0 = self._position(), np.array(ref.velocity)
        else:
            p0 = self._position()
            v0 = self.vehicle.velocity_ned.copy() if self.vehicle_airborne() else np.zeros(3)
        if ref is not None and ref.yaw_mode == YAW_ANGLE:
            yaw = ref.yaw
        else:
            yaw = self.vehicle.yaw if self.vehicle.yaw is not None else self._yaw_ref
        return p0, v0, float(yaw)

    def _notice(self, message: str) -> None:
        self.message = message
        self._notices.append(message)

    def _enter(self, code: int, source: str, now: float, message: str,
               notice: bool = False) -> str:
        """Switch to ``code``; returns a note about the pattern (empty if none)."""
        if code != self._state:
            self._previous = self._state
        self._state, self._from, self._t_entry = code, source, now
        self.message = message
        if notice:
            self._notices.append(message)
        p0, v0, yaw = self._start()
        self._yaw_ref = yaw
        self._traj, self._traj_t0 = None, now
        self._hold_reason = None
        self._velocity_command_ned = v0.copy()
        planner = self.planner
        plan = None
        if code == st.IDLE:
            self._ref = None
            self._disarm_t = -math.inf
        elif code == st.KILL:
            self._ref = None
            self._kill_sent = False
        elif code == st.TAKEOFF:
            self._kill_until = -math.inf
            self._armed_seen = self.vehicle.armed
            self._arm_t = -math.inf
            self._ground = p0
            if self.vehicle_airborne():
                plan = planner.takeoff(p0, v0, yaw)
        elif code == st.LAND:
            self._armed_seen = self.vehicle.armed
            self._disarm_t = -math.inf
            if self.vehicle.armed:
                plan = planner.land(p0, v0, yaw)
        else:
            build = {
                st.HOVER: lambda: planner.hover(p0, v0, yaw),
                st.HOLD_POSE: lambda: planner.hold_pose(p0, v0, yaw, self._position()),
                st.COMPASS: lambda: planner.compass(p0, v0, yaw),
                st.WAYPOINTS: lambda: planner.waypoints(p0, v0, yaw, self._waypoints,
                                                        self._waypoint_speed,
                                                        self._waypoint_dwell),
                st.FIGURE_EIGHT: lambda: planner.figure_eight(p0, v0, yaw),
                st.CIRCLE: lambda: planner.circle(p0, v0, yaw),
                st.RECTANGLE: lambda: planner.rectangle(p0, v0, yaw),
                st.SHUTTLE_X: lambda: planner.shuttle(p0, v0, yaw, 0),
                st.SHUTTLE_Y: lambda: planner.shuttle(p0, v0, yaw, 1),
                st.STEPS_X: lambda: planner.velocity_steps(p0, v0, yaw, 0),
                st.STEPS_Y: lambda: planner.velocity_steps(p0, v0, yaw, 1),
            }.get(code)
            plan = build() if build is not None else None
        if plan is None:
            return ''
        self._traj = plan.chain
        if st.STATES[code].kind != 'trajectory' or math.isinf(plan.chain.duration):
            return ''
        note = f'about {plan.chain.duration:.0f} s'
        if not plan.fits:
            note += '; larger than the geofence: it will be clipped'
        elif plan.moved > 0.01:
            note += f'; first moving {plan.moved:.2f} m to fit the geofence'
        return note

    # ------------------------------------------------------------------- step

    def step(self, now: float) -> FsmOutput:
        """Advance to ``now``: automatic transitions, the setpoint, the commands."""
        if self._t_entry is None:
            self._t_entry = now
        dt = 0.0 if self._last_step is None else min(0.1, max(0.0, now - self._last_step))
        self._last_step = now
        commands: list[str] = []
        self._auto(now, commands)
        sp = self._setpoint(now, dt, commands)
        clamped: tuple[str, ...] = ()
        if sp is not None:
            result = self.fence.apply(sp, self.vehicle.position_ned,
                                      landing=self._state == st.LAND)
            sp, clamped = result.setpoint, result.clamped
            if clamped and clamped != self._last_clamped:
                self._notice(f'geofence: limited {", ".join(clamped)}')
            self._ref = sp
        self._last_clamped = clamped
        if (self._state == st.IDLE and now < self._kill_until
                and now - self._kill_t >= KILL_REPEAT_PERIOD):
            commands.append('kill')
            self._kill_t = now
        key = (self._state, self._t_entry)
        changed = key != self._last_key
        self._last_key = key
        notices, self._notices = tuple(self._notices), []
        return FsmOutput(sp, tuple(commands), self._state, st.name_of(self._state),
                         self._previous, self._from, now - self._t_entry, self.message,
                         changed, notices, clamped)

    def _touched_down(self, now: float) -> bool:
        vehicle = self.vehicle
        if not vehicle.landed or vehicle.landed_since is None:
            return False
        low = vehicle.position_ned is None or -vehicle.position_ned[2] <= \
            self.params.fence.altitude_min + self.params.landed_altitude
        return now - vehicle.landed_since >= self.params.touchdown_time and low

    def _auto(self, now: float, commands: list[str]) -> None:
        s, vehicle = self._state, self.vehicle
        kind = st.STATES[s].kind
        if s == st.KILL:
            if self._kill_sent:
                self._enter(st.IDLE, self._from, now, 'killed: motors off; idle (0)', True)
        elif s == st.TAKEOFF:
            self._auto_takeoff(now, commands)
        elif s == st.LAND:
            if not vehicle.armed:
                text = 'landed and disarmed: idle (0)' if self._armed_seen else \
                    'on the ground and disarmed: idle (0)'
                self._enter(st.IDLE, 'auto', now, text, True)
            elif self._touched_down(now) and \
                    now - self._disarm_t >= self.params.disarm_retry_period:
                commands.append('disarm')
                self._disarm_t = now
        elif s == st.IDLE:
            if vehicle.armed and self._touched_down(now) and \
                    now - self._disarm_t >= self.params.disarm_retry_period:
                commands.append('disarm')
                self._disarm_t = now
        elif not vehicle.armed:
            self._enter(st.IDLE, 'auto', now, 'the controller reports disarmed: idle (0)', True)
        elif kind == 'trajectory' and self._traj is not None and \
                self._traj.sample(now - self._traj_t0).done:
            self._enter(st.HOVER, 'auto', now,
                        f'{st.name_of(s)} done: hovering (2)', True)

    def _auto_takeoff(self, now: float, commands: list[str]) -> None:
        vehicle, params = self.vehicle, self.params
        if vehicle.armed:
            self._armed_seen = True
        if not vehicle.armed:
            if self._armed_seen:
                self._enter(st.IDLE, 'auto', now, 'disarmed during take-off: idle (0)', True)
            elif now - self._t_entry > params.arm_timeout:   # type: ignore[operator]
                self._enter(st.IDLE, 'auto', now,
                            f'take-off abandoned: still disarmed {params.arm_timeout:g} s after '
                            'ARM (estimator healthy? controller running?): idle (0)', True)
            elif now - self._arm_t >= params.arm_retry_period:
                commands.append('arm')
                self._arm_t = now
            return
        if self._traj is None:
            self._traj = self.planner.takeoff(self._ground, np.zeros(3), self._yaw_ref).chain
            self._traj_t0 = now
            return
        t = now - self._traj_t0
        if not self._traj.sample(t).done:
            return
        target_z = self._traj.end.position[2]
        z = vehicle.position_ned[2] if vehicle.position_ned is not None else target_z
        if abs(z - target_z) <= params.takeoff_tolerance:
            self._enter(st.HOVER, 'auto', now, 'hover height reached: hovering (2)', True)
        elif t - self._traj.duration > params.takeoff_timeout:
            self._enter(st.HOVER, 'auto', now,
                        f'hover height not reached {params.takeoff_timeout:g} s after the climb '
                        f'(altitude {-z:.2f} m): hovering (2) where it is', True)

    def _setpoint(self, now: float, dt: float, commands: list[str]) -> Setpoint | None:
        s = self._state
        if s == st.IDLE:
            return None
        if s == st.KILL:
            commands.append('kill')
            self._kill_sent = True
            self._kill_until = now + self.params.kill_repeat_time
            self._kill_t = now
            return None
        if s == st.TAKEOFF and self._traj is None:
            return Setpoint(3, FRAME_WORLD, vec3(self._ground), yaw_mode=YAW_ANGLE,
                            yaw=self._yaw_ref)
        if s == st.PHONE:
            return self._phone_setpoint(now, dt)
        if s == st.EXTERNAL:
            return self._external_setpoint(now)
        if self._traj is None:
            return None
        sample = self._traj.sample(now - self._traj_t0)
        if sample.mode == MODE_VELOCITY:     # velocity only: the position is the vehicle's
            sample = dataclasses.replace(sample, position=self._position())
        return sample.setpoint()

    def _hold(self, now: float, reason: str, message: str) -> Setpoint:
        """Brake and hold (phone/external went quiet); the message once per hold."""
        if self._hold_reason is None:
            p0, v0, yaw = self._start()
            self._yaw_ref = yaw
            self._traj, self._traj_t0 = self.planner.hover(p0, v0, yaw).chain, now
        if self._hold_reason != reason:
            self._notice(message)
        self._hold_reason = reason
        assert self._traj is not None
        return self._traj.sample(now - self._traj_t0).setpoint()

    def _measured_yaw(self) -> float:
        return self.vehicle.yaw if self.vehicle.yaw is not None else self._yaw_ref

    def _phone_setpoint(self, now: float, dt: float) -> Setpoint:
        params = self.params
        fresh = self._phone is not None and now - self._phone[0] <= params.phone_timeout
        if not fresh:
            if self._phone is None:
                return self._hold(now, 'none', 'no phone command yet: holding position')
            return self._hold(now, 'timeout', f'phone commands stopped for '
                              f'{params.phone_timeout:g} s: holding position')
        assert self._phone is not None
        command = self._phone[1]
        if command.mode == PHONE_POSITION:
            return self._hold(now, 'position', 'phone: position hold')
        if self._hold_reason is not None:
            if self._hold_reason == 'timeout':
                self._notice('phone commands resumed: velocity control')
            self._hold_reason = None
            ref = self._ref
            self._velocity_command_ned = np.array(ref.velocity) \
                if ref is not None and ref.uses_velocity else np.zeros(3)
        yaw_now = self._measured_yaw()
        target = rotate_z(yaw_now, command.velocity)
        delta = target - self._velocity_command_ned
        limit = params.velocity_slew * dt
        norm = float(np.linalg.norm(delta))
        if norm > limit:
            delta *= limit / norm
        self._velocity_command_ned = self._velocity_command_ned + delta
        yaw_mode, yaw_rate = YAW_ANGLE, 0.0
        if command.yaw_lock:
            pass
        elif abs(command.yaw_rate) > 1e-9:
            yaw_mode = YAW_RATE
            yaw_rate = max(-params.yaw_rate_max, min(params.yaw_rate_max, command.yaw_rate))
            self._yaw_ref = yaw_now
        else:
            error = wrap_angle(command.yaw - self._yaw_ref)
            step = params.yaw_rate_max * dt
            self._yaw_ref = wrap_angle(self._yaw_ref + max(-step, min(step, error)))
        return Setpoint(MODE_VELOCITY, FRAME_WORLD, vec3(self._position()),
                        vec3(self._velocity_command_ned), (0.0, 0.0, 0.0), yaw_mode, self._yaw_ref,
                        yaw_rate)

    def _external_setpoint(self, now: float) -> Setpoint:
        params = self.params
        if not self._external_fresh(now):
            return self._hold(now, 'timeout', f'external setpoints stopped for '
                              f'{params.external_timeout:g} s: holding position')
        if self._hold_reason is not None:
            self._notice('external setpoints resumed')
            self._hold_reason = None
        assert self._external is not None
        return self._to_world(self._external[1])

    def _to_world(self, sp: Setpoint) -> Setpoint:
        """Convert an external setpoint to FRAME_WORLD with the current pose and yaw."""
        yaw_now = self._measured_yaw()
        here = self._position()

        def rot(v: Vec3) -> np.ndarray:
            if sp.frame == FRAME_HEADING:
                return rotate_z(yaw_now, v)
            if sp.frame == FRAME_BODY:
                return rotate_body(self.vehicle.attitude, v) if self.vehicle.attitude is not None \
                    else rotate_z(yaw_now, v)
            return np.array(v, dtype=float)

        position = np.array(sp.position) if sp.frame == FRAME_WORLD else here + rot(sp.position)
        if not sp.uses_position:
            position = here
        yaw_mode, yaw_rate = YAW_ANGLE, 0.0
        if sp.yaw_mode == YAW_ANGLE:
            self._yaw_ref = wrap_angle(sp.yaw)
        elif sp.yaw_mode == YAW_RATE:
            yaw_mode = YAW_RATE
            yaw_rate = max(-self.params.yaw_rate_max, min(self.params.yaw_rate_max, sp.yaw_rate))
            self._yaw_ref = yaw_now
        else:
            assert sp.yaw_mode == YAW_HOLD
        velocity = rot(sp.velocity) if sp.uses_velocity else np.zeros(3)
        return Setpoint(sp.mode, FRAME_WORLD, vec3(position), vec3(velocity),
                        vec3(rot(sp.acceleration)), yaw_mode, self._yaw_ref, yaw_rate)
