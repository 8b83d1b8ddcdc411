"""The one-line live status of a running graph (pure formatting; the node is status_line_node).

One line, at most every ``period`` s and only when something changed at a
coarse resolution (``change_key``: 0.1 m, 0.1 m/s, 0.5 deg, or any state,
mode or failsafe change), else every ``heartbeat`` s, so a terminal shows
the flight without flooding:

    [status] fsm 2 hover | armed AUTO_POSITION | pos N 0.00 E 0.00 alt 1.00 m |
    speed 0.02 m/s | att err 0.12 deg

Position and speed are the estimator's (NED; altitude = -z); the attitude
error is the angle between the estimate and the simulator's truth, shown
only when /sim/truth exists.
"""

from __future__ import annotations

import dataclasses
import math

CONTROL_MODES = {0: 'MANUAL', 1: 'AUTO_VELOCITY', 2: 'AUTO_POSITION', 3: 'LAND', 4: 'HOLD',
                 5: 'MANUAL_VELOCITY'}
FAILSAFES = {0: '', 1: 'SETPOINT_TIMEOUT', 2: 'SETPOINT_LOST', 3: 'ESTIMATOR_INVALID',
             4: 'RC_LOST', 5: 'KILLED'}


@dataclasses.dataclass
class Snapshot:
    """What the line shows; None = not received yet."""

    fsm_state: int | None = None
    fsm_name: str = ''
    armed: bool | None = None
    control_mode: int | None = None
    failsafe: int = 0
    position_ned: tuple[float, float, float] | None = None
    velocity_ned: tuple[float, float, float] | None = None
    attitude_error_deg: float | None = None


def quaternion_angle_deg(q_a, q_b) -> float:
    """Angle [deg] between two unit quaternions (w, x, y, z)."""
    dot = abs(sum(a * b for a, b in zip(q_a, q_b, strict=True)))
    return math.degrees(2.0 * math.acos(min(1.0, dot)))


def format_line(s: Snapshot) -> str:
    """The status line of a snapshot."""
    parts = ['fsm ' + (f'{s.fsm_state} {s.fsm_name}' if s.fsm_state is not None else '-')]
    if s.armed is None:
        parts.append('controller -')
    else:
        mode = CONTROL_MODES.get(s.control_mode or 0, str(s.control_mode))
        failsafe = FAILSAFES.get(s.failsafe, str(s.failsafe))
        parts.append(('armed ' if s.armed else 'disarmed ') + mode
                     + (f' FAILSAFE {failsafe}' if failsafe else ''))
    if s.position_ned is not None:
        n, e, d = s.position_ned
        parts.append(f'pos N {n:.2f} E {e:.2f} alt {-d:.2f} m')
    if s.velocity_ned is not None:
        parts.append(f'speed {math.sqrt(sum(v * v for v in s.velocity_ned)):.2f} m/s')
    if s.attitude_error_deg is not None:
        parts.append(f'att err {s.attitude_error_deg:.2f} deg')
    return '[status] ' + ' | '.join(parts)


def change_key(s: Snapshot) -> tuple:
    """What counts as a change worth a line: states exactly, numbers coarsely."""
    def q(v, step):
        return None if v is None else tuple(round(c / step) for c in v)

    speed = None if s.velocity_ned is None else math.sqrt(sum(v * v for v in s.velocity_ned))
    return (s.fsm_state, s.armed, s.control_mode, s.failsafe, q(s.position_ned, 0.1),
            None if speed is None else round(speed / 0.1),
            None if s.attitude_error_deg is None else round(s.attitude_error_deg / 0.5))


class Throttle:
    """Decides when to print: on change at most every ``period`` s, else every ``heartbeat``."""

    def __init__(self, period: float = 2.0, heartbeat: float = 10.0):
        """Times in seconds."""
        self.period, self.heartbeat = period, heartbeat
        self._last_t = -math.inf
        self._last_key: object = None

    def due(self, t: float, key: object) -> bool:
        """Whether to print at time ``t`` a line whose ``change_key`` is ``key``."""
        if t - self._last_t < self.period:
            return False
        if key == self._last_key and t - self._last_t < self.heartbeat:
            return False
        self._last_t, self._last_key = t, key
        return True
