"""Arming, commands, setpoint checks and failsafes of mc_att_vel_controller (pure logic).

Decides, at every control step, whether the motors may run and what the
flight controller should fly. Times are seconds on the caller's clock.

| situation | mode | failsafe |
|---|---|---|
| fresh setpoint (age <= ``hold_timeout``) | AUTO_POSITION / AUTO_VELOCITY | NONE |
| no setpoint for ``hold_timeout`` (0.5 s) | HOLD where it went quiet | SETPOINT_TIMEOUT |
| no setpoint for ``land_timeout`` (5 s) | LAND at the current x, y | SETPOINT_LOST |
| estimator uninitialised or stale | LAND on attitude only | ESTIMATOR_INVALID |
| KILL | motors off at once, until re-armed | KILLED |

ARM is accepted only while disarmed with a healthy estimator (and, when an
RC is present, the throttle stick low); DISARM only on the ground; KILL
always. LAND disarms after ``touchdown_time`` on the ground. A setpoint is
refused as a whole when its mode is 0 (not set) or unknown, and when a field
its mode uses is NaN/Inf; every refusal is counted and has a message.
"""

from __future__ import annotations

import dataclasses
import math

from vaa_controller.flight_controller import (
    MODE_POSITION,
    MODE_POSITION_VELOCITY,
    MODE_VELOCITY,
    YAW_ANGLE,
    YAW_HOLD,
    YAW_RATE,
    Setpoint,
)

ARM, DISARM, KILL = 1, 2, 3
MODE_MANUAL, MODE_AUTO_VELOCITY, MODE_AUTO_POSITION, MODE_LAND, MODE_HOLD = 0, 1, 2, 3, 4
FAILSAFE_NONE, FAILSAFE_SETPOINT_TIMEOUT, FAILSAFE_SETPOINT_LOST = 0, 1, 2
FAILSAFE_ESTIMATOR_INVALID, FAILSAFE_RC_LOST, FAILSAFE_KILLED = 3, 4, 5


@dataclasses.dataclass(frozen=True)
class SupervisorParams:
    """Timeouts [s] and speeds [m/s] of the failsafes."""

    hold_timeout: float = 0.5
    land_timeout: float = 5.0
    land_speed: float = 0.5
    touchdown_time: float = 1.0
    arm_throttle_max: float = -0.8      # RC throttle channel in [-1, 1] must be below this

    def __post_init__(self) -> None:
        """Validate the ordering of the timeouts."""
        if not (0 < self.hold_timeout < self.land_timeout and self.land_speed > 0
                and self.touchdown_time >= 0):
            raise ValueError(f'invalid supervisor parameters: {self}')


@dataclasses.dataclass(frozen=True)
class Decision:
    """What to fly this step."""

    armed: bool
    mode: int
    failsafe: int
    setpoint: Setpoint | None        # None: motors off (disarmed, killed)
    attitude_only: bool = False      # land level on attitude alone (no usable estimate)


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

    def command(self, t: float, command: int, estimator_ok: bool, landed: bool,
                throttle: float | None = None) -> bool:
        """Apply a VehicleCommand; False (with ``message``) when refused."""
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
            if throttle is not None and throttle > self.p.arm_throttle_max:
                self.message = 'ARM refused: throttle stick not low'
                return False
            self.armed, self.killed, self._landing = True, False, False
            self._ground_since = None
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
        used: list[tuple[str, tuple[float, ...] | float]] = []
        if sp.mode in (MODE_POSITION, MODE_POSITION_VELOCITY):
            used.append(('position', sp.position))
        if sp.mode in (MODE_VELOCITY, MODE_POSITION_VELOCITY):
            used.append(('velocity', sp.velocity))
        used.append(('acceleration', sp.acceleration))
        if sp.yaw_mode == YAW_ANGLE:
            used.append(('yaw', sp.yaw))
        elif sp.yaw_mode == YAW_RATE:
            used.append(('yaw_rate', sp.yaw_rate))
        reason = None
        if sp.mode not in (MODE_POSITION, MODE_VELOCITY, MODE_POSITION_VELOCITY):
            reason = (f'mode {sp.mode} is not set (0) or unknown: use 1 position, 2 velocity, '
                      '3 both')
        elif sp.yaw_mode not in (YAW_HOLD, YAW_ANGLE, YAW_RATE):
            reason = f'yaw_mode {sp.yaw_mode} unknown'
        else:
            for name, value in used:
                values = value if isinstance(value, tuple) else (value,)
                if not all(math.isfinite(v) for v in values):
                    reason = f'{name} is not finite'
                    break
        if reason is not None:
            self.rejected_setpoints += 1
            self.message = f'setpoint refused: {reason}'
            return False
        self._setpoint, self._setpoint_t = sp, t
        self._hold = None
        return True

    def decide(self, t: float, estimator_ok: bool, landed: bool, position_ned) -> Decision:
        """The decision for this control step."""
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
            self._landing = True
            return Decision(True, MODE_LAND, FAILSAFE_ESTIMATOR_INVALID, land, True)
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
