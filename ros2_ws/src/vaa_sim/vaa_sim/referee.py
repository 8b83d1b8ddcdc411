"""The simulator's referee: was the live flight safe, judged from the true state alone.

Pure (no ROS, no clock): fed the truth at every IMU sample and the position
setpoints the vehicle received, it keeps

* the worst true tilt (angle between body down and world down) and when it happened;
* every touchdown (airborne -> resting on z = 0, as :mod:`vaa_sim.quadrotor`
  models the ground), classed as a **landing** when the last airborne
  sample was gentle: vertical speed <= ``landing_speed_z``, horizontal speed
  <= ``landing_speed_xy`` and tilt <= ``landing_tilt``; anything else is a
  ground contact outside a landing (a crash, a flip into the ground, a
  figure-eight flown into the floor);
* the horizontal tracking error of the true position against the position
  setpoints (modes 1 and 3 of vaa_msgs/TrajectorySetpoint), as
  ``../shared/tools/flight_check.py`` computes it: the distance at each
  setpoint's arrival to the latest truth.

A flight is **unsafe** when the tilt passed ``tilt_limit`` or a ground contact
was not a landing. The live sim node reports the verdict in one line at exit
and exits non-zero on an unsafe flight (``scripts/start.sh --headless`` then
fails); docs/SIMULATOR.md, "The referee".
"""

from __future__ import annotations

import dataclasses
import math

#: setpoint modes that carry a position (vaa_msgs/TrajectorySetpoint MODE_POSITION, ..._VELOCITY)
POSITION_MODES = (1, 3)


@dataclasses.dataclass(frozen=True)
class RefereeLimits:
    """Limits of a safe flight (angles in radians, speeds in m/s)."""

    tilt_limit: float = math.radians(60.0)
    landing_speed_z: float = 1.0
    landing_speed_xy: float = 0.5
    landing_tilt: float = math.radians(20.0)


@dataclasses.dataclass(frozen=True)
class Touchdown:
    """One airborne -> ground transition, with the last airborne sample's values."""

    t: float                 # [s] simulation time of the first sample on the ground
    speed_z: float           # [m/s] downward speed just before
    speed_xy: float          # [m/s] horizontal speed just before
    tilt: float              # [rad] tilt just before
    landing: bool


def tilt_of(q_ned_frd) -> float:
    """Angle [rad] between body down and world down of a unit quaternion (w, x, y, z)."""
    _, x, y, _ = q_ned_frd
    return math.acos(max(-1.0, min(1.0, 1.0 - 2.0 * (x * x + y * y))))


class Referee:
    """Judges one flight; see the module docstring."""

    def __init__(self, limits: RefereeLimits | None = None) -> None:
        """Start with no sample."""
        self.limits = limits or RefereeLimits()
        self.worst_tilt = 0.0
        self.worst_tilt_t = math.nan
        self.touchdowns: list[Touchdown] = []
        self._errors_sq = 0.0
        self._errors = 0
        self._position_xy: tuple[float, float] | None = None
        self._last: tuple[float, tuple, float, bool] | None = None   # (t, v_ned, tilt, landed)

    def truth(self, t: float, position_ned, velocity_ned, q_ned_frd, landed: bool) -> None:
        """One true state (NED, SI) at simulation time ``t`` [s]."""
        tilt = tilt_of(q_ned_frd)
        if tilt > self.worst_tilt:
            self.worst_tilt, self.worst_tilt_t = tilt, t
        last = self._last
        if landed and last is not None and not last[3]:
            v = last[1]
            speed_z, speed_xy = float(v[2]), math.hypot(v[0], v[1])
            lim = self.limits
            landing = (speed_z <= lim.landing_speed_z and speed_xy <= lim.landing_speed_xy
                       and last[2] <= lim.landing_tilt)
            self.touchdowns.append(Touchdown(t, speed_z, speed_xy, last[2], landing))
        self._last = (t, tuple(velocity_ned), tilt, bool(landed))
        self._position_xy = (float(position_ned[0]), float(position_ned[1]))

    def setpoint(self, mode: int, position_ned) -> None:
        """A setpoint the vehicle received; position setpoints are scored against the truth."""
        if mode not in POSITION_MODES or self._position_xy is None:
            return
        x, y = float(position_ned[0]), float(position_ned[1])
        if not (math.isfinite(x) and math.isfinite(y)):
            return
        px, py = self._position_xy
        self._errors_sq += (px - x) ** 2 + (py - y) ** 2
        self._errors += 1

    @property
    def tracking_rms(self) -> float:
        """[m] horizontal RMS of truth against the position setpoints (NaN: none yet)."""
        return math.sqrt(self._errors_sq / self._errors) if self._errors else math.nan

    @property
    def contacts_outside_landing(self) -> list[Touchdown]:
        """The touchdowns that were not landings."""
        return [c for c in self.touchdowns if not c.landing]

    @property
    def unsafe(self) -> bool:
        """Tilt beyond the limit, or a ground contact outside a landing."""
        return self.worst_tilt > self.limits.tilt_limit or bool(self.contacts_outside_landing)

    def verdict(self) -> str:
        """One line: safe or UNSAFE, and why."""
        tilt = f'worst true tilt {math.degrees(self.worst_tilt):.1f} deg'
        if math.isfinite(self.worst_tilt_t):
            tilt += f' at {self.worst_tilt_t:.1f} s'
        landings = sum(c.landing for c in self.touchdowns)
        text = (f'{tilt}, {landings} landing(s), tracking {self.tracking_rms:.3f} m RMS')
        bad = self.contacts_outside_landing
        reasons = []
        if self.worst_tilt > self.limits.tilt_limit:
            reasons.append(f'tilt beyond {math.degrees(self.limits.tilt_limit):.0f} deg')
        if bad:
            c = bad[0]
            reasons.append(f'{len(bad)} ground contact(s) outside a landing, the first at '
                           f'{c.t:.1f} s ({c.speed_z:.1f} m/s down, {c.speed_xy:.1f} m/s '
                           f'sideways, tilt {math.degrees(c.tilt):.0f} deg)')
        if reasons:
            return f'UNSAFE flight: {"; ".join(reasons)}: {text}'
        return f'safe flight: {text}'
