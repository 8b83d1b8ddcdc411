"""The geofence and speed limits applied to every setpoint the ground station sends (pure).

Box (defaults: the paper's lab): ``|x| <= x_max``, ``|y| <= y_max`` and
altitude ``altitude_min .. altitude_max`` above the origin, i.e. NED
``z`` in ``[-altitude_max, -altitude_min]``. For a FRAME_WORLD setpoint:

1. the position (modes 1 and 3) is clamped into the box;
2. the velocity (modes 2 and 3) is limited to ``|v_xy| <= v_xy_max`` (the
   horizontal vector is scaled, keeping its direction) and
   ``|v_z| <= v_z_max``;
3. towards a face: in modes 1 and 3, when the (clamped) position is on a
   face, the velocity component through it is zeroed; in mode 2 (velocity
   only) the velocity towards a face is limited to the stopping curve
   ``sqrt(2 edge_decel d)``, where ``d`` is the distance of the vehicle's
   measured position to that face (beyond the face ``-sqrt(2 edge_decel
   |d|)``: back inside). Velocity commands slow down before the fence at
   ``edge_decel`` and never push through it, and a brake from any speed the
   curve allows stops inside if it decelerates at ``1.5 edge_decel`` or more
   (the FSM checks ``brake_accel``). While landing the floor is exempt (the
   ground stops the vehicle, and the controller needs the downward push to
   detect touchdown);
4. the acceleration feed-forward is limited to ``accel_max`` and its
   component towards a face is zeroed on or beyond that face.

:class:`FenceResult` says what was changed (``position.x``, ``velocity.xy``,
``edge.y`` ...), counting only changes larger than ``report_tolerance``.
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np
from numpy.typing import ArrayLike

from ground_station_fsm.trajectories import FRAME_WORLD, Box, Setpoint, vec3

AXES = 'xyz'


@dataclasses.dataclass(frozen=True)
class GeofenceParams:
    """Limits of the flight volume and of the setpoint speeds (SI units)."""

    x_max: float = 1.7            # [m] |x| limit (north)
    y_max: float = 1.7            # [m] |y| limit (east)
    altitude_min: float = 0.0     # [m] lowest altitude above the origin (the floor)
    altitude_max: float = 1.5     # [m] highest altitude above the origin
    v_xy_max: float = 3.0         # [m/s] horizontal speed limit
    v_z_max: float = 1.5          # [m/s] vertical speed limit
    edge_decel: float = 0.5       # [m/s^2] speed towards a face <= sqrt(2 edge_decel distance)
    accel_max: float = 5.0        # [m/s^2] acceleration feed-forward limit
    report_tolerance: float = 0.01  # [m, m/s, m/s^2] smaller changes are not reported

    def __post_init__(self) -> None:
        """Refuse an empty box or non-positive limits (ValueError naming the field)."""
        for name in ('x_max', 'y_max', 'v_xy_max', 'v_z_max', 'edge_decel', 'accel_max'):
            value = getattr(self, name)
            if not (math.isfinite(value) and value > 0):
                raise ValueError(f'geofence {name} = {value} must be positive')
        if not (0 <= self.altitude_min < self.altitude_max < math.inf):
            raise ValueError(f'geofence altitudes must satisfy 0 <= altitude_min < '
                             f'altitude_max, got {self.altitude_min}, {self.altitude_max}')
        if not self.report_tolerance >= 0:
            raise ValueError('geofence report_tolerance must not be negative')

    @property
    def box(self) -> Box:
        """The box in NED [m]: ((x_lo, x_hi), (y_lo, y_hi), (z_lo, z_hi))."""
        return ((-self.x_max, self.x_max), (-self.y_max, self.y_max),
                (-self.altitude_max, -self.altitude_min))


@dataclasses.dataclass(frozen=True)
class FenceResult:
    """The limited setpoint and what was changed (empty = nothing)."""

    setpoint: Setpoint
    clamped: tuple[str, ...]


class Geofence:
    """Applies :class:`GeofenceParams` to FRAME_WORLD setpoints."""

    def __init__(self, params: GeofenceParams | None = None):
        """Keep the limits."""
        self.p = params or GeofenceParams()
        self.box = self.p.box

    def contains(self, position: ArrayLike, tolerance: float = 0.0) -> bool:
        """Whether ``position`` [m NED] is inside the box (grown by ``tolerance``)."""
        p = vec3(position)
        return all(lo - tolerance <= p[i] <= hi + tolerance
                   for i, (lo, hi) in enumerate(self.box))

    def _room(self, p: float, lo: float, hi: float, on_face_only: bool
              ) -> tuple[float, float]:
        """Largest velocity towards ``hi`` and smallest towards ``lo`` allowed at ``p``."""
        if on_face_only:                 # position modes: only zero through a face
            return (math.inf if p < hi else 0.0), (-math.inf if p > lo else 0.0)
        a = 2.0 * self.p.edge_decel
        d_hi, d_lo = hi - p, p - lo
        up = math.copysign(math.sqrt(a * abs(d_hi)), d_hi)
        down = -math.copysign(math.sqrt(a * abs(d_lo)), d_lo)
        return up, down

    def apply(self, sp: Setpoint, position_ned: ArrayLike | None = None,
              landing: bool = False) -> FenceResult:
        """Limit ``sp`` (FRAME_WORLD); ``position_ned`` is the vehicle's, for mode 2.

        Raises:
            ValueError: if ``sp`` is not in FRAME_WORLD (convert it first).
        """
        if sp.frame != FRAME_WORLD:
            raise ValueError('the geofence applies to FRAME_WORLD setpoints only')
        p_tol = self.p.report_tolerance
        clamped: list[str] = []
        position = np.array(sp.position, dtype=float)
        velocity = np.array(sp.velocity, dtype=float)
        accel = np.array(sp.acceleration, dtype=float)
        if sp.uses_position:
            for i, (lo, hi) in enumerate(self.box):
                value = min(hi, max(lo, position[i]))
                if abs(value - position[i]) > p_tol:
                    clamped.append(f'position.{AXES[i]}')
                position[i] = value
            reference: np.ndarray | None = position
        else:
            reference = None if position_ned is None else np.array(vec3(position_ned))
        if sp.uses_velocity:
            horizontal = math.hypot(velocity[0], velocity[1])
            if horizontal > self.p.v_xy_max:
                velocity[:2] *= self.p.v_xy_max / horizontal
                if horizontal - self.p.v_xy_max > p_tol:
                    clamped.append('velocity.xy')
            if abs(velocity[2]) > self.p.v_z_max:
                if abs(velocity[2]) - self.p.v_z_max > p_tol:
                    clamped.append('velocity.z')
                velocity[2] = math.copysign(self.p.v_z_max, velocity[2])
        norm = float(np.linalg.norm(accel))
        if norm > self.p.accel_max:
            accel *= self.p.accel_max / norm
            if norm - self.p.accel_max > p_tol:
                clamped.append('acceleration')
        if reference is not None:
            for i, (lo, hi) in enumerate(self.box):
                up, down = self._room(reference[i], lo, hi, sp.uses_position)
                if landing and i == 2:
                    up = math.inf            # the floor: the ground stops the vehicle
                if sp.uses_velocity:
                    value = min(up, max(down, velocity[i]))
                    if abs(value - velocity[i]) > p_tol:
                        clamped.append(f'edge.{AXES[i]}')
                    velocity[i] = value
                if (accel[i] > 0 and up <= 0) or (accel[i] < 0 and down >= 0):
                    accel[i] = 0.0
        out = dataclasses.replace(sp, position=vec3(position), velocity=vec3(velocity),
                                  acceleration=vec3(accel))
        return FenceResult(out, tuple(clamped))
