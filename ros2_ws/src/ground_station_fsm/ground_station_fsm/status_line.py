"""The one-line live status of a running graph (pure core; the node is status_line_node).

One line, at most every ``period`` s and only when something changed at a
coarse resolution (``change_key``: 0.1 m, 0.1 m/s, 0.5 deg, 0.1 of the
real-time factor, or any state, mode, failsafe, missed-period count or
unsafe verdict change), else every ``heartbeat`` s, so a terminal shows the
flight without flooding:

    [status] fsm 2 hover | armed AUTO_POSITION | pos N 0.00 E 0.00 alt 1.00 m |
    speed 0.02 m/s | att err 0.12 deg | rt x0.98

It shows what the ground station hears: the controller status and the
estimator state over the radio (/gs/control/status, /gs/estimator/state), the
position from the Vicon (/gs/mocap/pose; NED, altitude = -z; the estimator
state carries no position), the speed from the estimate. In simulation it
adds the attitude error, the angle between the estimate and the simulator's
truth (/sim/truth/low_rate) slerped to the estimate's stamp
(:func:`attitude_error_deg`), and the simulator's real-time factor, its
missed control periods (``LOCKSTEP TIMEOUTS n`` in lockstep, ``MISSED PERIODS
n`` in real time) and the referee's ``UNSAFE: <verdict>`` from /sim/status.
"""

from __future__ import annotations

import dataclasses
import itertools
import math
from collections.abc import Sequence

from vaa_common import codes

Quaternion = tuple[float, float, float, float]   # (w, x, y, z)
#: (stamp [s], attitude) of a truth sample or an estimate.
Stamped = tuple[float, Quaternion]

SIM_MODE_LOCKSTEP = codes.SimStatus.MODE_LOCKSTEP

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
    real_time_factor: float | None = None       # None: no /sim/status yet; NaN: not measured yet
    sim_mode: int | None = None                 # vaa_msgs/SimStatus.MODE_*
    periods_missed_recent: int = 0
    unsafe: bool = False
    unsafe_message: str = ''


def quaternion_angle_deg(q_a, q_b) -> float:
    """Angle [deg] between two unit quaternions (w, x, y, z)."""
    dot = abs(sum(a * b for a, b in zip(q_a, q_b, strict=True)))
    return math.degrees(2.0 * math.acos(min(1.0, dot)))


def slerp(q_a: Quaternion, q_b: Quaternion, f: float) -> Quaternion:
    """Unit quaternion a fraction ``f`` (0..1) of the short way from ``q_a`` to ``q_b``."""
    dot = sum(a * b for a, b in zip(q_a, q_b, strict=True))
    if dot < 0.0:                       # q and -q are one rotation: take the short arc
        q_b, dot = tuple(-c for c in q_b), -dot
    if dot > 0.9995:                    # nearly equal: lerp, normalised, is exact enough
        q = [a + f * (b - a) for a, b in zip(q_a, q_b, strict=True)]
    else:
        theta = math.acos(dot)
        wa, wb = math.sin((1.0 - f) * theta), math.sin(f * theta)
        q = [wa * a + wb * b for a, b in zip(q_a, q_b, strict=True)]
    norm = math.sqrt(sum(c * c for c in q))
    return tuple(c / norm for c in q)  # type: ignore[return-value]


def truth_attitude_at(truth: Sequence[Stamped], t: float) -> Quaternion | None:
    """The truth attitude at ``t`` [s], slerped between the two samples that bracket it.

    Args:
        truth: Truth samples ``(stamp s, q)``, stamps increasing.
        t: Time [s] on the same clock (the estimate's stamp).

    Returns:
        The interpolated attitude, or None when no two samples bracket ``t``
        (``t`` before the first or after the last sample).
    """
    for (t0, q0), (t1, q1) in itertools.pairwise(truth):
        if t0 <= t <= t1:
            return q0 if t1 == t0 else slerp(q0, q1, (t - t0) / (t1 - t0))
    if len(truth) == 1 and truth[0][0] == t:
        return truth[0][1]
    return None


def attitude_error_deg(estimates: Sequence[Stamped], truth: Sequence[Stamped]) -> float | None:
    """Angle [deg] of the newest estimate that truth brackets against the slerped truth.

    The estimate comes over the radio at 10 Hz and the truth at 20 Hz: their
    stamps (IMU sample times) rarely coincide, so the truth is interpolated
    to the estimate's stamp. An estimate newer than the last truth sample is
    not scored yet (its bracketing sample is still on its way); an older one is.

    Args:
        estimates: Estimates ``(stamp s, q)``, stamps increasing.
        truth: Truth samples ``(stamp s, q)``, stamps increasing.

    Returns:
        The error, or None when truth brackets no estimate (keep the previous one).
    """
    for t, q_est in reversed(estimates):
        q_true = truth_attitude_at(truth, t)
        if q_true is not None:
            return quaternion_angle_deg(q_est, q_true)
    return None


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
    if s.real_time_factor is not None:
        rt = s.real_time_factor
        parts.append(f'rt x{rt:.2f}' if math.isfinite(rt) else 'rt x-')
    if s.periods_missed_recent > 0:
        what = 'LOCKSTEP TIMEOUTS' if s.sim_mode == SIM_MODE_LOCKSTEP else 'MISSED PERIODS'
        parts.append(f'{what} {s.periods_missed_recent}')
    if s.unsafe:
        parts.append(f'UNSAFE: {s.unsafe_message}' if s.unsafe_message else 'UNSAFE')
    return '[status] ' + ' | '.join(parts)


def change_key(s: Snapshot) -> tuple:
    """What counts as a change worth a line: states exactly, numbers coarsely."""
    def q(v, step):
        return None if v is None else tuple(round(c / step) for c in v)

    speed = None if s.velocity_ned is None else math.sqrt(sum(v * v for v in s.velocity_ned))
    rt = s.real_time_factor
    return (s.fsm_state, s.armed, s.control_mode, s.failsafe, q(s.position_ned, 0.1),
            None if speed is None else round(speed / 0.1),
            None if s.attitude_error_deg is None else round(s.attitude_error_deg / 0.5),
            None if rt is None else (round(rt / 0.1) if math.isfinite(rt) else 'nan'),
            s.sim_mode if s.periods_missed_recent > 0 else None, s.periods_missed_recent,
            s.unsafe, s.unsafe_message if s.unsafe else '')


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
