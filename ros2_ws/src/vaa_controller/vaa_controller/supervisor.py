"""Arming, commands, setpoint checks and failsafes of mc_att_vel_controller (pure logic).

Decides, at every control step, whether the motors may run and what the
flight controller should fly. Times are seconds on the caller's clock.

| situation | mode | failsafe |
|---|---|---|
| fresh setpoint (age <= ``hold_timeout``) | AUTO_POSITION / AUTO_VELOCITY | NONE |
| no setpoint for ``hold_timeout`` (0.5 s) | HOLD where it went quiet | SETPOINT_TIMEOUT |
| no setpoint for ``land_timeout`` (5 s) | LAND at the current x, y | SETPOINT_LOST |
| estimator uninitialised or stale | LAND on attitude only | ESTIMATOR_INVALID |
| estimator healthy again after that | LAND (latched until disarmed) | ESTIMATOR_INVALID |
| RC channel 5 low, RC fresh | MANUAL (attitude sticks) / MANUAL_VELOCITY | NONE |
| RC channel 5 was low, RC lost for ``rc_timeout`` | LAND at the current x, y | RC_LOST |
| KILL | motors off at once, until re-armed | KILLED |

Integrators are reset (``Decision.reset_integrators``) when the loops in use
change (manual attitude, manual velocity, automatic) and when the estimator
re-initialises or resets its aiding; switching between the automatic modes
(position, velocity, hold, land) keeps them, since they all run the same
velocity loop and its integrator holds the model error (mass, drag) that
the next mode needs too.

ARM is accepted only while disarmed with a healthy estimator that has
inertial velocity aiding (Vicon/GPS; status OK, not DEGRADED: the
automatic modes need it; with RC channel 5 low, manual flight on attitude
sticks, DEGRADED is enough) and, when an RC is present, the throttle stick
low; DISARM only on the ground; KILL
always. LAND disarms after ``touchdown_time`` on the ground. A setpoint is
refused as a whole when its mode is 0 (not set) or unknown, and when a
component its mode uses is NaN/Inf or beyond its plausibility limit
(``SetpointLimits``); each bad component is counted and named in the message.
"""

from __future__ import annotations

import dataclasses
import math

from vaa_common import codes
from vaa_controller.flight_controller import (
    FRAME_BODY,
    FRAME_HEADING,
    FRAME_WORLD,
    MODE_POSITION,
    MODE_POSITION_VELOCITY,
    MODE_VELOCITY,
    YAW_ANGLE,
    YAW_HOLD,
    YAW_RATE,
    Setpoint,
)
from vaa_controller.manual import (
    ManualCommand,
    ManualParams,
    channels_valid,
    command_from_sticks,
    manual_selected,
)

_CMD, _ST = codes.VehicleCommand, codes.ControllerStatus
ARM, DISARM, KILL = _CMD.ARM, _CMD.DISARM, _CMD.KILL
MODE_MANUAL, MODE_AUTO_VELOCITY = _ST.MODE_MANUAL, _ST.MODE_AUTO_VELOCITY
MODE_AUTO_POSITION, MODE_LAND, MODE_HOLD = _ST.MODE_AUTO_POSITION, _ST.MODE_LAND, _ST.MODE_HOLD
MODE_MANUAL_VELOCITY = _ST.MODE_MANUAL_VELOCITY
FAILSAFE_NONE, FAILSAFE_SETPOINT_TIMEOUT = _ST.FAILSAFE_NONE, _ST.FAILSAFE_SETPOINT_TIMEOUT
FAILSAFE_SETPOINT_LOST, FAILSAFE_ESTIMATOR_INVALID = (_ST.FAILSAFE_SETPOINT_LOST,
                                                      _ST.FAILSAFE_ESTIMATOR_INVALID)
FAILSAFE_RC_LOST, FAILSAFE_KILLED = _ST.FAILSAFE_RC_LOST, _ST.FAILSAFE_KILLED


@dataclasses.dataclass(frozen=True)
class SupervisorParams:
    """Timeouts [s] and speeds [m/s] of the failsafes."""

    hold_timeout: float = 0.5
    land_timeout: float = 5.0
    land_speed: float = 0.5
    touchdown_time: float = 1.0
    arm_throttle_max: float = -0.8      # RC throttle channel in [-1, 1] must be below this
    manual: ManualParams = dataclasses.field(default_factory=ManualParams)
    #: plausibility limits of setpoint components: |position| [m], |velocity| [m/s],
    #: |acceleration| [m/s^2], |yaw_rate| [rad/s]; beyond them a setpoint is refused
    position_limit: float = 1000.0
    velocity_limit: float = 20.0
    acceleration_limit: float = 30.0
    yaw_rate_limit: float = 2.0 * math.pi

    def __post_init__(self) -> None:
        """Validate the ordering of the timeouts and positive limits."""
        if not (0 < self.hold_timeout < self.land_timeout and self.land_speed > 0
                and self.touchdown_time >= 0 and -1.0 <= self.arm_throttle_max <= 1.0
                and min(self.position_limit, self.velocity_limit, self.acceleration_limit,
                        self.yaw_rate_limit) > 0):
            raise ValueError(f'invalid supervisor parameters: {self}')


@dataclasses.dataclass(frozen=True)
class Decision:
    """What to fly this step."""

    armed: bool
    mode: int
    failsafe: int
    setpoint: Setpoint | None        # None: motors off, or manual flight (``manual``)
    attitude_only: bool = False      # land level on attitude alone (no usable estimate)
    manual: ManualCommand | None = None   # manual flight: what the sticks ask for
    reset_integrators: bool = False  # the loops changed or the estimator reset

    @property
    def motors_on(self) -> bool:
        """Whether this step flies (armed with a setpoint, manual sticks or attitude-only)."""
        return self.armed and (self.setpoint is not None or self.manual is not None)


class Supervisor:
    """State machine around the flight controller; no clocks, no I/O."""

    def __init__(self, params: SupervisorParams | None = None):
        """Start disarmed."""
        self.p = params or SupervisorParams()
        self.armed = False
        self.killed = False
        self.rejected_setpoints = 0
        self.message = ''
        self._setpoint: Setpoint | None = None
        self._setpoint_t = -math.inf
        self._hold: Setpoint | None = None
        self._ground_since: float | None = None
        self._landing = False
        self._rc: tuple[float, ...] | None = None
        self._rc_t = -math.inf
        self._rc_manual = False          # channel 5 low in the last valid RC sample
        self._loops: str | None = None   # 'manual', 'manual_velocity', 'auto'
        self._reset_pending = False
        self._estimator: tuple[bool, int] | None = None
        self._estimator_lost = False

    def rc(self, t: float, channels, valid: bool) -> None:
        """An RC sample: ``channels`` in [-1, 1] (vaa_msgs/RcInput), receiver ``valid`` flag."""
        if valid and channels_valid(channels):
            self._rc = tuple(float(c) for c in channels)
            self._rc_t = t
            self._rc_manual = manual_selected(self._rc)

    def rc_throttle(self, t: float) -> float | None:
        """The throttle stick if a fresh RC sample exists (for the arming check), else None."""
        if self._rc is None or t - self._rc_t > self.p.manual.rc_timeout:
            return None
        return self._rc[2]

    def estimator(self, initialized: bool, aiding_resets: int) -> None:
        """Note the estimator state; re-initialisation or an aiding reset resets integrators."""
        if self._estimator is not None:
            was_init, resets = self._estimator
            if (initialized and not was_init) or aiding_resets != resets:
                self._reset_pending = True
        self._estimator = (initialized, aiding_resets)

    def _finish(self, d: Decision) -> Decision:
        """Flag an integrator reset when the loops in use change (see the module docstring)."""
        loops = None
        if d.motors_on:
            loops = ('auto' if d.manual is None else
                     'manual_velocity' if d.manual.velocity_sticks else 'manual')
        reset = self._reset_pending or (loops is not None and loops != self._loops)
        self._loops = loops
        self._reset_pending = False
        return dataclasses.replace(d, reset_integrators=reset) if reset else d

    def command(self, t: float, command: int, estimator_ok: bool, landed: bool,
                throttle: float | None = None, aided: bool = True) -> bool:
        """Apply a VehicleCommand; False (with ``message``) when refused.

        ``estimator_ok``: initialised, running and fresh; ``aided``: with inertial
        velocity aiding (EstimatorState status OK), needed to arm for the automatic
        modes.
        """
        if command == KILL:
            self.armed, self.killed, self._landing = False, True, False
            self.message = 'KILL: motors off'
            return True
        if command == ARM:
            if self.armed:
                self.message = 'ARM ignored: already armed'
                return True
            if not estimator_ok:
                self.message = 'ARM refused: the estimator is not initialised and healthy'
                return False
            if not aided and not (self._rc_manual and self.rc_throttle(t) is not None):
                self.message = ('ARM refused: the estimator has no Vicon/GPS velocity aiding '
                                '(DEGRADED); arm in manual mode (RC channel 5 low) to fly '
                                'without it')
                return False
            if throttle is not None and throttle > self.p.arm_throttle_max:
                self.message = 'ARM refused: throttle stick not low'
                return False
            self.armed, self.killed, self._landing = True, False, False
            self._ground_since = None
            self._estimator_lost = False
            if self._setpoint is None or t - self._setpoint_t > self.p.hold_timeout:
                # no current setpoint: hold where it stands while they come (then the timeouts)
                self._setpoint, self._setpoint_t, self._hold = None, t, None
            self.message = 'armed'
            return True
        if command == DISARM:
            if self.armed and not landed:
                self.message = 'DISARM refused: airborne (use LAND or KILL)'
                return False
            self.armed = False
            self.message = 'disarmed'
            return True
        self.message = f'unknown command {command}'
        return False

    def setpoint(self, t: float, sp: Setpoint) -> bool:
        """Accept a setpoint, or refuse it (counted) with a message naming the reason."""
        p = self.p
        used: list[tuple[str, tuple[float, ...], float]] = []
        if sp.mode in (MODE_POSITION, MODE_POSITION_VELOCITY):
            used.append(('position', sp.position, p.position_limit))
        if sp.mode in (MODE_VELOCITY, MODE_POSITION_VELOCITY):
            used.append(('velocity', sp.velocity, p.velocity_limit))
        used.append(('acceleration', sp.acceleration, p.acceleration_limit))
        if sp.yaw_mode == YAW_ANGLE:
            used.append(('yaw', (sp.yaw,), 100.0))
        elif sp.yaw_mode == YAW_RATE:
            used.append(('yaw_rate', (sp.yaw_rate,), p.yaw_rate_limit))
        bad: list[str] = []
        if sp.mode not in (MODE_POSITION, MODE_VELOCITY, MODE_POSITION_VELOCITY):
            bad.append(f'mode {sp.mode} is not set (0) or unknown: use 1 position, 2 velocity, '
                       '3 both')
        elif sp.yaw_mode not in (YAW_HOLD, YAW_ANGLE, YAW_RATE):
            bad.append(f'yaw_mode {sp.yaw_mode} unknown: use 0 hold, 1 angle, 2 rate')
        elif sp.frame not in (FRAME_WORLD, FRAME_HEADING, FRAME_BODY):
            bad.append(f'frame {sp.frame} unknown: use 0 world, 1 heading, 2 body')
        else:
            for name, values, limit in used:
                axes = 'xyz' if len(values) == 3 else ('',)
                for axis, v in zip(axes, values, strict=True):
                    label = f'{name}.{axis}' if axis else name
                    if not math.isfinite(v):
                        bad.append(f'{label} is not finite')
                    elif abs(v) > limit:
                        bad.append(f'{label} = {v:g} beyond +-{limit:g}')
        if bad:
            self.rejected_setpoints += len(bad)
            self.message = 'setpoint refused: ' + '; '.join(bad)
            return False
        self._setpoint, self._setpoint_t = sp, t
        self._hold = None
        return True

    def decide(self, t: float, estimator_ok: bool, landed: bool, position_ned) -> Decision:
        """The decision for this control step."""
        return self._finish(self._decide(t, estimator_ok, landed, position_ned))

    def _decide(self, t: float, estimator_ok: bool, landed: bool, position_ned) -> Decision:
        p = self.p
        if self.killed:
            return Decision(False, MODE_MANUAL, FAILSAFE_KILLED, None)
        if not self.armed:
            return Decision(False, MODE_MANUAL, FAILSAFE_NONE, None)
        if landed and self._landing:
            self._ground_since = t if self._ground_since is None else self._ground_since
            if t - self._ground_since >= p.touchdown_time:
                self.armed, self._landing = False, False
                self.message = 'landed: disarmed'
                return Decision(False, MODE_MANUAL, FAILSAFE_NONE, None)
        else:
            self._ground_since = None
        land = Setpoint(MODE_VELOCITY, velocity=(0.0, 0.0, p.land_speed), yaw_mode=YAW_HOLD)
        if not estimator_ok:
            if not self._estimator_lost:
                self.message = 'estimator stale or invalid: attitude-only landing on the IMU'
            self._estimator_lost = self._landing = True
            return Decision(True, MODE_LAND, FAILSAFE_ESTIMATOR_INVALID, land, True)
        if self._estimator_lost:        # latched: a recovered estimator only lands it
            return Decision(True, MODE_LAND, FAILSAFE_ESTIMATOR_INVALID, land)
        if self._rc_manual:
            if self.rc_throttle(t) is not None:
                self._landing = False
                cmd = command_from_sticks(self._rc, p.manual)
                mode = MODE_MANUAL_VELOCITY if cmd.velocity_sticks else MODE_MANUAL
                return Decision(True, mode, FAILSAFE_NONE, None, manual=cmd)
            if not self._landing:
                self.message = 'RC lost in manual mode: landing'
            self._landing = True
            return Decision(True, MODE_LAND, FAILSAFE_RC_LOST, land)
        age = t - self._setpoint_t
        if self._setpoint is not None and age <= p.hold_timeout:
            self._landing = False
            mode = MODE_AUTO_VELOCITY if self._setpoint.mode == MODE_VELOCITY else \
                MODE_AUTO_POSITION
            return Decision(True, mode, FAILSAFE_NONE, self._setpoint)
        if age <= p.land_timeout:
            if self._hold is None:
                self._hold = Setpoint(MODE_POSITION,
                                      position=tuple(float(v) for v in position_ned))
                self.message = 'no setpoint for 0.5 s: holding position'
            return Decision(True, MODE_HOLD, FAILSAFE_SETPOINT_TIMEOUT, self._hold)
        if not self._landing:
            self.message = 'no setpoint for 5 s: landing'
        self._landing = True
        return Decision(True, MODE_LAND, FAILSAFE_SETPOINT_LOST, land)
