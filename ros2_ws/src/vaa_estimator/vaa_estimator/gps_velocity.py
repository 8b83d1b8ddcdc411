"""GNSS velocity as the estimator's inertial velocity aiding (the paper's v_meas outdoors).

Pure: numpy-free floats, no clock, no I/O. What mc_quat_pos_control does for
motion capture (differencing, checks), this does for a GNSS receiver, whose
velocity is measured by the receiver itself (Doppler) and arrives late:

- **Latency.** A u-blox M8/M9 reports a velocity about 0.1 s after the
  instant it describes (PX4's EKF2_GPS_DELAY defaults to 110 ms, ArduPilot's
  GPS_DELAY_MS to 200 ms with its own buffer). The measurement is stamped
  ``t - delay_s`` so that the estimator compares it with its own estimate of
  that instant (its one-second history, av_estimator).
- **Checks.** A sample is refused (and counted) when it is not finite, faster
  than ``max_speed``, its reported speed accuracy is worse than
  ``max_speed_accuracy``, the last fix says there is no fix, or it implies an
  acceleration above ``max_accel`` from the previous accepted sample (a
  multipath jump); its stamp must also advance.
- **Noise.** The receiver's own speed accuracy (PX4 ``s_variance_m_s``, ArduPilot
  ``GPA.SAcc``) weighs the innovation: full up to ``nominal_accuracy`` (EKF2's default
  GPS velocity noise, 0.3 m/s), ``(nominal / sigma)^2`` beyond, as a Kalman gain
  falls with the measurement's variance.
- **Position.** The latest fix, as north/east/down metres from the first
  fix (flat earth: a flight is kilometres at most), moved on to the velocity's
  instant by the velocity, goes with it (the estimator moves it on for its
  position output and uses its height for ground detection).
"""

from __future__ import annotations

import dataclasses
import math

from vaa_estimator.av_estimator import VelocityInput

EARTH_RADIUS = 6_378_137.0       # [m] WGS84 equatorial radius


@dataclasses.dataclass(frozen=True)
class GpsVelocityParams:
    """Settings of the GNSS velocity checks (units in the names' comments)."""

    delay_s: float = 0.11            # [s] receiver latency: velocity stamped this much earlier
    max_speed: float = 50.0          # [m/s] faster samples are refused
    max_speed_accuracy: float = 1.0  # [m/s] samples reporting a worse 1-sigma accuracy refused
    max_accel: float = 40.0          # [m/s^2] implied acceleration beyond this = outlier
    fix_timeout: float = 1.0         # [s] a fix older than this is not attached
    nominal_accuracy: float = 0.3    # [m/s] a reported speed accuracy up to this has full
    #                                  weight; worse ones (sigma) weigh (nominal / sigma)^2

    def validate(self) -> GpsVelocityParams:
        """Raise ValueError when a value is outside its range; return self."""
        checks = {'delay_s': (0.0, 2.0), 'max_speed': (0.1, 500.0),
                  'max_speed_accuracy': (0.01, 100.0), 'max_accel': (1.0, 1000.0),
                  'fix_timeout': (0.01, 100.0), 'nominal_accuracy': (0.01, 10.0)}
        for name, (low, high) in checks.items():
            value = getattr(self, name)
            if not (isinstance(value, int | float) and math.isfinite(value)
                    and low <= value <= high):
                raise ValueError(f'{name} = {value!r} is not in [{low}, {high}]')
        return self


@dataclasses.dataclass(frozen=True)
class GpsFix:
    """A GNSS position fix (sensor_msgs/NavSatFix values)."""

    t: float              # [s] stamp
    lat_deg: float
    lon_deg: float
    alt_m: float
    valid: bool           # the receiver has a fix


@dataclasses.dataclass(frozen=True)
class GpsResult:
    """What :meth:`GpsVelocity.update` made of one velocity sample."""

    accepted: bool
    reason: str                       # why refused, one line ('' if accepted)
    measurement: VelocityInput | None
    kind: str = ''                    # the refusal's kind: one of REFUSALS ('' if accepted)


#: The kinds of refusal (``GpsResult.kind``), for counting them.
REFUSALS = ('not finite', 'accuracy', 'speed', 'no fix', 'stamp', 'jump')


class GpsVelocity:
    """Turns GNSS velocity samples and fixes into the estimator's ``VelocityInput``."""

    def __init__(self, params: GpsVelocityParams | None = None):
        """Start with no fix and nothing accepted."""
        self.p = (params or GpsVelocityParams()).validate()
        self.origin: GpsFix | None = None      # the first valid fix: the local NED origin
        self.fix: GpsFix | None = None
        self.rejected = 0
        self.accepted = 0
        self._last: tuple[float, tuple[float, float, float]] | None = None
        self._jumps = 0                        # consecutive samples refused as jumps

    def add_fix(self, fix: GpsFix) -> None:
        """Store the latest fix; the first valid one becomes the local origin."""
        if not all(math.isfinite(v) for v in (fix.t, fix.lat_deg, fix.lon_deg, fix.alt_m)):
            fix = dataclasses.replace(fix, valid=False)
        if fix.valid and self.origin is None:
            self.origin = fix
        self.fix = fix

    def position_ned(self, fix: GpsFix) -> tuple[float, float, float] | None:
        """The fix as metres north, east, down of the origin (flat earth), or None."""
        o = self.origin
        if o is None or not fix.valid:
            return None
        north = math.radians(fix.lat_deg - o.lat_deg) * EARTH_RADIUS
        east = (math.radians(fix.lon_deg - o.lon_deg) * EARTH_RADIUS
                * math.cos(math.radians(o.lat_deg)))
        return (north, east, -(fix.alt_m - o.alt_m))

    def update(self, t: float, v_ned: tuple[float, float, float],
               speed_accuracy: float = 0.0) -> GpsResult:
        """One velocity sample stamped ``t`` [s] (NED m/s; accuracy 1-sigma m/s, 0 = unknown)."""
        kind, reason = self._check(t, v_ned, speed_accuracy)
        if kind:
            self.rejected += 1
            return GpsResult(False, reason, None, kind)
        self._last = (t, v_ned)
        self.accepted += 1
        v = (float(v_ned[0]), float(v_ned[1]), float(v_ned[2]))
        position = None
        fix = self.fix
        if fix is not None and abs(t - fix.t) <= self.p.fix_timeout:
            fixed = self.position_ned(fix)
            if fixed is not None:     # moved on to the velocity's instant by the velocity
                dt = t - fix.t
                position = (fixed[0] + v[0] * dt, fixed[1] + v[1] * dt, fixed[2] + v[2] * dt)
        weight = 1.0
        if math.isfinite(speed_accuracy) and speed_accuracy > self.p.nominal_accuracy:
            weight = (self.p.nominal_accuracy / speed_accuracy) ** 2
        t_meas = t - self.p.delay_s
        return GpsResult(True, '', VelocityInput(
            t=t_meas, velocity_ned=v, q_ned_frd=None, position_ned=position,
            t_pose=t_meas, weight=weight))

    def _check(self, t: float, v: tuple[float, float, float], acc: float) -> tuple[str, str]:
        """(kind, reason) of a refusal (:data:`REFUSALS`), ('', '') to accept."""
        p = self.p
        if not (math.isfinite(t) and len(v) == 3 and all(math.isfinite(c) for c in v)):
            return 'not finite', 'not finite'
        if math.isfinite(acc) and acc > p.max_speed_accuracy:
            return 'accuracy', (f'speed accuracy {acc:.2f} m/s worse than '
                                f'{p.max_speed_accuracy:g}')
        speed = math.sqrt(v[0] ** 2 + v[1] ** 2 + v[2] ** 2)
        if speed > p.max_speed:
            return 'speed', f'speed {speed:.1f} m/s above {p.max_speed:g}'
        if self.fix is not None and not self.fix.valid and abs(t - self.fix.t) <= p.fix_timeout:
            return 'no fix', 'no fix'
        if self._last is not None:
            dt = t - self._last[0]
            if dt <= 0.0:
                return 'stamp', 'stamp does not advance'
            last = self._last[1]
            jump = math.sqrt(sum((v[i] - last[i]) ** 2 for i in range(3)))
            if jump > p.max_accel * max(dt, 0.05) and dt < 1.0 and self._jumps < 2:
                self._jumps += 1        # the third in a row is believed: the motion is real
                return 'jump', f'jump of {jump:.1f} m/s in {dt:.2f} s'
        self._jumps = 0
        return '', ''
