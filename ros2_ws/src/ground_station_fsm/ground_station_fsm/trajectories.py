"""Time-parameterised setpoint generators of the ground station (pure: numpy + stdlib).

Every trajectory is a :class:`Chain` of pieces sampled at ``t`` seconds
since the state was entered; a sample is a NED position [m], velocity
[m/s], acceleration [m/s^2] (feed-forward), a yaw [rad] and a setpoint mode.

Continuity. A state never starts from where its pattern begins but from the
last setpoint sent (position ``p0``, velocity ``v0``): first a :class:`Brake`
brings ``v0`` to rest smoothly (velocity ``v0 (1 - s(t/T))`` with the cubic
smoothstep ``s``, ``T = 1.5 |v0| / brake_accel``, so the deceleration never
exceeds ``brake_accel``; near a fence face it brakes harder, up to the
fence's ``accel_max``, so as to stop inside), then a :class:`Line` flies to the pattern's start,
then the pattern runs. Every piece starts and ends at rest or at the state
the next piece starts in, so position and velocity are continuous, and the
velocity changes by at most ``a_max dt`` between two samples ``dt`` apart,
where ``a_max`` is the largest acceleration of the pieces (``accel``,
``brake_accel``, or the curve's phase-rate terms: ``Chain.max_accel``).
Only the acceleration feed-forward may jump, by
at most the acceleration the previous state had at the switch.

Patterns (NED, altitude = -z; ``box`` = the geofence):

* take-off: vertical :class:`Line` from the ground to the hover height;
* hover: brake, hold; hold-pose: brake, then a line back to the pose given;
* land: brake, then :class:`Descend` at ``land_speed`` down to the floor,
  where the position stops and the downward velocity stays as a push
  into the ground (so that the controller detects touchdown);
* compass: lines to N, E, S, W at ``compass_radius`` from the origin and back
  to the origin, at hover height, dwelling ``dwell`` s at each point;
* waypoints: lines through a YAML list (:func:`parse_waypoints`);
* figure-eight: ``x = A sin(phi)``, ``y = B sin(2 phi)`` about its crossing
  point, which is the (fitted) start; ``phi`` is time-warped
  (:class:`PhaseCurve`) so it starts and ends at rest at the centre;
* circle: radius R through the start, centre R south (-x) of it, leaving
  towards the east (+y): clockwise seen from above;
* rectangle: corners start, +x, +x+y, +y, dwelling ``corner_dwell``;
* shuttle along x or y: from the centre to one end, ``shuttle_cycles`` times
  across and back at ``shuttle_speed`` (constant-speed legs for drag
  identification), back to the centre;
* velocity steps along x or y: velocity-mode setpoints ``+v, 0, -v, 0``
  held ``step_time`` s each, ramped at ``accel``.

A relative pattern (figure-eight, circle, rectangle, shuttles, steps) is
moved, before it starts, so that all of it lies ``fit_margin`` inside the
fence (:func:`fit_start`): a line takes the vehicle to the moved start.
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Iterable, Sequence
from typing import Protocol

import numpy as np
import yaml
from numpy.typing import ArrayLike, NDArray

from vaa_common import codes
from vaa_common.rotations import quat_to_rotmat

FloatArray = NDArray[np.float64]
Vec3 = tuple[float, float, float]

_SP = codes.TrajectorySetpoint
MODE_NOT_SET, MODE_POSITION = _SP.MODE_NOT_SET, _SP.MODE_POSITION
MODE_VELOCITY, MODE_POSITION_VELOCITY = _SP.MODE_VELOCITY, _SP.MODE_POSITION_VELOCITY
YAW_HOLD, YAW_ANGLE, YAW_RATE = _SP.YAW_HOLD, _SP.YAW_ANGLE, _SP.YAW_RATE
FRAME_WORLD, FRAME_HEADING, FRAME_BODY = _SP.FRAME_WORLD, _SP.FRAME_HEADING, _SP.FRAME_BODY
MODES = (MODE_POSITION, MODE_VELOCITY, MODE_POSITION_VELOCITY)
YAW_MODES = (YAW_HOLD, YAW_ANGLE, YAW_RATE)
FRAMES = (FRAME_WORLD, FRAME_HEADING, FRAME_BODY)

#: A box ((x_lo, x_hi), (y_lo, y_hi), (z_lo, z_hi)) in NED [m].
Box = tuple[tuple[float, float], tuple[float, float], tuple[float, float]]


@dataclasses.dataclass(frozen=True)
class Setpoint:
    """A setpoint with the fields of vaa_msgs/TrajectorySetpoint (NED/FRD, SI units).

    ``position`` is absolute NED in ``FRAME_WORLD`` and an offset from the
    current position in the other frames; ``velocity`` and ``acceleration``
    are in ``frame``. ``mode`` 0 means "not set" and is never sent.
    """

    mode: int
    frame: int = FRAME_WORLD
    position: Vec3 = (0.0, 0.0, 0.0)
    velocity: Vec3 = (0.0, 0.0, 0.0)
    acceleration: Vec3 = (0.0, 0.0, 0.0)
    yaw_mode: int = YAW_HOLD
    yaw: float = 0.0
    yaw_rate: float = 0.0

    @property
    def uses_position(self) -> bool:
        """Whether the mode tracks ``position``."""
        return self.mode in (MODE_POSITION, MODE_POSITION_VELOCITY)

    @property
    def uses_velocity(self) -> bool:
        """Whether the mode tracks ``velocity``."""
        return self.mode in (MODE_VELOCITY, MODE_POSITION_VELOCITY)


def vec3(v: ArrayLike) -> Vec3:
    """A plain float 3-tuple of a 3-vector."""
    a = np.asarray(v, dtype=float).reshape(3)
    return (float(a[0]), float(a[1]), float(a[2]))


def wrap_angle(a: float) -> float:
    """The angle ``a`` wrapped into [-pi, pi)."""
    return (a + math.pi) % (2.0 * math.pi) - math.pi


def rotate_z(yaw: float, v: ArrayLike) -> FloatArray:
    """Rotate a vector from the heading frame {C} (yaw ``yaw``) into NED."""
    x, y, z = vec3(v)
    c, s = math.cos(yaw), math.sin(yaw)
    return np.array([c * x - s * y, s * x + c * y, z])


def rotate_body(q: Sequence[float], v: ArrayLike) -> FloatArray:
    """Rotate a body FRD vector into NED with the FRD->NED quaternion ``(w, x, y, z)``."""
    return quat_to_rotmat(q) @ np.asarray(vec3(v))

def _smooth(tau: float) -> tuple[float, float, float]:
    """Cubic smoothstep s, its integral and its derivative at ``tau`` in [0, 1]."""
    tau = min(1.0, max(0.0, tau))
    return (3 * tau * tau - 2 * tau ** 3, tau ** 3 - 0.5 * tau ** 4, 6 * tau * (1 - tau))


@dataclasses.dataclass(frozen=True)
class Sample:
    """One setpoint of a trajectory (NED)."""

    position: FloatArray          # [m]
    velocity: FloatArray          # [m/s]
    acceleration: FloatArray      # [m/s^2]
    yaw: float                    # [rad]
    mode: int = MODE_POSITION_VELOCITY
    done: bool = False            # the trajectory is over (its last sample)

    def setpoint(self) -> Setpoint:
        """The FRAME_WORLD, YAW_ANGLE setpoint of this sample."""
        return Setpoint(self.mode, FRAME_WORLD, vec3(self.position), vec3(self.velocity),
                        vec3(self.acceleration), YAW_ANGLE, float(self.yaw), 0.0)


class Piece(Protocol):
    """A segment of a trajectory: ``sample(t)`` for ``0 <= t <= duration`` (may be inf)."""

    duration: float
    max_accel: float

    def sample(self, t: float) -> Sample:
        """The sample ``t`` seconds into the piece."""
        ...


def _zero() -> FloatArray:
    return np.zeros(3)


class Hold:
    """Stay at a position, at rest (``duration`` s; infinite by default)."""

    def __init__(self, position: ArrayLike, yaw: float, duration: float = math.inf):
        """Hold ``position`` [m] with heading ``yaw`` [rad]."""
        self.position = np.asarray(vec3(position))
        self.yaw = float(yaw)
        self.duration = float(duration)
        self.max_accel = 0.0

    def sample(self, t: float) -> Sample:
        """The held position."""
        return Sample(self.position.copy(), _zero(), _zero(), self.yaw)


class Brake:
    """Bring a moving setpoint to rest: ``v(t) = v0 (1 - s(t/T))``, ``T = 1.5 |v0| / accel``.

    With a ``box``, ``T`` is shortened when the stop point ``p0 + v0 T / 2``
    would lie beyond a face, so that it stops on or inside it, decelerating
    at up to ``hard_accel`` (a start already beyond a face stops as soon as
    ``hard_accel`` allows; the fence then clamps it).
    """

    def __init__(self, p0: ArrayLike, v0: ArrayLike, yaw: float, accel: float,
                 box: Box | None = None, hard_accel: float = math.inf):
        """Start at ``p0`` [m] with velocity ``v0`` [m/s]; peak deceleration ``accel``."""
        self.p0 = np.asarray(vec3(p0))
        self.v0 = np.asarray(vec3(v0))
        self.yaw = float(yaw)
        speed = float(np.linalg.norm(self.v0))
        big_t = 1.5 * speed / accel if speed > 1e-6 else 0.0
        if box is not None and big_t > 0:
            shortest = 1.5 * speed / hard_accel
            for i, (lo, hi) in enumerate(box):
                v = self.v0[i]
                room = hi - self.p0[i] if v > 0 else self.p0[i] - lo
                if abs(v) > 1e-9 and abs(v) * big_t / 2 > room:
                    big_t = max(shortest, min(big_t, 2 * max(room, 0.0) / abs(v)))
        self.duration = big_t
        self.max_accel = 1.5 * speed / big_t if big_t > 0 else 0.0
        self.end = self.p0 + self.v0 * self.duration / 2.0

    def sample(self, t: float) -> Sample:
        """Position, velocity and deceleration ``t`` s after the start."""
        big_t = self.duration
        if big_t <= 0.0:
            return Sample(self.p0.copy(), _zero(), _zero(), self.yaw)
        tau = min(1.0, max(0.0, t / big_t))
        s, _, ds = _smooth(tau)
        position = self.p0 + self.v0 * big_t * (tau - tau ** 3 + 0.5 * tau ** 4)
        return Sample(position, self.v0 * (1.0 - s), -self.v0 * ds / big_t, self.yaw)


class Profile:
    """Rest-to-rest distance profile: smoothstep ramps to ``speed``, cruise, ramp down.

    The ramps last ``1.5 speed / accel`` (peak acceleration ``accel``);
    a distance too short to reach ``speed`` lowers it. ``distance = inf``
    cruises for ever.
    """

    def __init__(self, distance: float, speed: float, accel: float):
        """Cover ``distance`` [m] at up to ``speed`` [m/s] with at most ``accel`` [m/s^2]."""
        if not (speed > 0 and accel > 0 and distance >= 0):
            raise ValueError(f'profile needs speed, accel > 0 and distance >= 0, got '
                             f'{distance}, {speed}, {accel}')
        self.distance = float(distance)
        ramp = 1.5 * speed / accel
        if math.isfinite(distance) and distance < speed * ramp:
            speed = math.sqrt(distance * accel / 1.5)
            ramp = 1.5 * speed / accel
        self.speed, self.ramp, self.accel = speed, ramp, accel
        if distance == 0.0:
            self.duration = 0.0
        elif math.isinf(distance):
            self.duration = math.inf
        else:
            self.duration = 2 * ramp + (distance - speed * ramp) / speed

    def at(self, t: float) -> tuple[float, float, float]:
        """Distance [m], speed [m/s] and acceleration [m/s^2] ``t`` s after the start."""
        if self.duration == 0.0:
            return 0.0, 0.0, 0.0
        v, ramp = self.speed, self.ramp
        t = max(0.0, min(t, self.duration))
        if t < ramp:
            s, integral, ds = _smooth(t / ramp)
            return v * ramp * integral, v * s, v * ds / ramp
        if t <= self.duration - ramp:
            return v * ramp / 2 + v * (t - ramp), v, 0.0
        s, integral, ds = _smooth((self.duration - t) / ramp)
        return self.distance - v * ramp * integral, v * s, -v * ds / ramp


class Line:
    """A straight line from ``a`` to ``b``, from rest to rest (:class:`Profile`)."""

    def __init__(self, a: ArrayLike, b: ArrayLike, yaw: float, speed: float, accel: float):
        """Fly from ``a`` to ``b`` [m] at up to ``speed`` with at most ``accel``."""
        self.a, self.b = np.asarray(vec3(a)), np.asarray(vec3(b))
        self.yaw = float(yaw)
        delta = self.b - self.a
        length = float(np.linalg.norm(delta))
        self.unit = delta / length if length > 1e-9 else _zero()
        self.profile = Profile(length if length > 1e-9 else 0.0, speed, accel)
        self.duration = self.profile.duration
        self.max_accel = accel if self.duration > 0 else 0.0

    def sample(self, t: float) -> Sample:
        """The point of the line ``t`` s after the start."""
        s, ds, dds = self.profile.at(t)
        return Sample(self.a + self.unit * s, self.unit * ds, self.unit * dds, self.yaw)


class Turn:
    """Turn on the spot from ``yaw_a`` to ``yaw_b`` (shortest way) at up to ``rate``."""

    def __init__(self, position: ArrayLike, yaw_a: float, yaw_b: float, rate: float,
                 accel: float):
        """Turn at ``position`` [m]; ``rate`` [rad/s], ``accel`` [rad/s^2]."""
        self.position = np.asarray(vec3(position))
        self.yaw_a = float(yaw_a)
        self.delta = wrap_angle(float(yaw_b) - float(yaw_a))
        self.profile = Profile(abs(self.delta), rate, accel)
        self.duration = self.profile.duration
        self.max_accel = 0.0

    def sample(self, t: float) -> Sample:
        """The heading ``t`` s after the start, at rest."""
        s, _, _ = self.profile.at(t)
        yaw = wrap_angle(self.yaw_a + math.copysign(s, self.delta))
        return Sample(self.position.copy(), _zero(), _zero(), yaw)


class Descend:
    """Go down at ``speed`` (ramped at ``accel``) at fixed x, y until ``floor_z``, then push.

    Once the position reaches the floor it stays there while the downward
    velocity feed-forward stays ``speed``: the controller keeps asking to go
    down and detects touchdown. Lasts for ever.
    """

    def __init__(self, start: ArrayLike, yaw: float, speed: float, accel: float,
                 floor_z: float):
        """Descend from ``start`` [m] (NED, z down) to ``floor_z``."""
        self.start = np.asarray(vec3(start))
        self.yaw = float(yaw)
        self.floor_z = float(floor_z)
        self.profile = Profile(math.inf, speed, accel)
        self.duration = math.inf
        self.max_accel = accel

    def sample(self, t: float) -> Sample:
        """The descending point ``t`` s after the start."""
        s, ds, dds = self.profile.at(t)
        position = self.start.copy()
        position[2] = min(self.floor_z, self.start[2] + s) if self.start[2] < self.floor_z \
            else self.start[2]
        acceleration = np.array([0.0, 0.0, dds if position[2] < self.floor_z else 0.0])
        return Sample(position, np.array([0.0, 0.0, ds]), acceleration, self.yaw)


class Shape(Protocol):
    """A closed curve ``f(phi)`` relative to its start (``f(0) = 0``), ``phi`` in rad."""

    def __call__(self, phi: float) -> tuple[FloatArray, FloatArray, FloatArray]:
        """(f, df/dphi, d2f/dphi2) at ``phi``."""
        ...


def figure_eight_shape(half_length: float, half_width: float) -> Shape:
    """``(A sin phi, B sin 2 phi, 0)``: crossing point at the start, lobes along x."""
    a, b = half_length, half_width

    def shape(phi: float) -> tuple[FloatArray, FloatArray, FloatArray]:
        s1, c1, s2, c2 = math.sin(phi), math.cos(phi), math.sin(2 * phi), math.cos(2 * phi)
        return (np.array([a * s1, b * s2, 0.0]), np.array([a * c1, 2 * b * c2, 0.0]),
                np.array([-a * s1, -4 * b * s2, 0.0]))

    return shape


def circle_shape(radius: float) -> Shape:
    """A circle through the start, centre ``radius`` south (-x) of it, turning towards +y."""
    r = radius

    def shape(phi: float) -> tuple[FloatArray, FloatArray, FloatArray]:
        s, c = math.sin(phi), math.cos(phi)
        return (np.array([r * c - r, r * s, 0.0]), np.array([-r * s, r * c, 0.0]),
                np.array([-r * c, -r * s, 0.0]))

    return shape


class PhaseCurve:
    """A closed curve flown ``cycles`` times with a time-warped phase.

    ``phi'`` ramps from 0 to ``w = 2 pi / period`` with the smoothstep over
    ``ramp`` s, stays at ``w`` and ramps back down: the curve starts and
    ends at rest at its start point. Duration ``cycles period + ramp``.
    """

    def __init__(self, start: ArrayLike, shape: Shape, yaw: float, period: float,
                 cycles: int, ramp: float, max_speed_per_rate: float,
                 max_accel_per_rate2: float):
        """``max_*`` bound ``|f'|`` and ``|f''|`` (for :attr:`max_accel`)."""
        if not (period > 0 and cycles >= 1 and 0 < ramp <= cycles * period):
            raise ValueError(f'curve needs period > 0, cycles >= 1, 0 < ramp <= cycles period '
                             f'(got {period}, {cycles}, {ramp})')
        self.start = np.asarray(vec3(start))
        self.shape, self.yaw = shape, float(yaw)
        self.w = 2 * math.pi / period
        self.ramp = float(ramp)
        self.total_phase = 2 * math.pi * cycles
        self.duration = cycles * period + ramp
        self.max_accel = (max_accel_per_rate2 * self.w ** 2
                          + max_speed_per_rate * 1.5 * self.w / self.ramp)

    def phase(self, t: float) -> tuple[float, float, float]:
        """phi, dphi/dt, d2phi/dt2 at ``t``."""
        w, ramp, big_t = self.w, self.ramp, self.duration
        t = max(0.0, min(t, big_t))
        if t < ramp:
            s, integral, ds = _smooth(t / ramp)
            return w * ramp * integral, w * s, w * ds / ramp
        if t <= big_t - ramp:
            return w * ramp / 2 + w * (t - ramp), w, 0.0
        s, integral, ds = _smooth((big_t - t) / ramp)
        return self.total_phase - w * ramp * integral, w * s, -w * ds / ramp

    def sample(self, t: float) -> Sample:
        """The point of the curve ``t`` s after the start."""
        phi, dphi, ddphi = self.phase(t)
        f, df, ddf = self.shape(phi)
        return Sample(self.start + f, df * dphi, ddf * dphi ** 2 + df * ddphi, self.yaw)


class VelocitySteps:
    """Velocity-mode setpoints along ``axis``: a list of (velocity, hold) ramped at ``accel``."""

    def __init__(self, start: ArrayLike, axis: ArrayLike, yaw: float,
                 steps: Sequence[tuple[float, float]], accel: float):
        """``steps``: (speed [m/s] along ``axis``, time held [s]) from rest, back to rest."""
        self.start = np.asarray(vec3(start))
        self.axis = np.asarray(vec3(axis))
        self.yaw = float(yaw)
        self.accel = accel
        self.max_accel = accel
        # segments: (t0, duration, v_from, v_to, s0) with the ramp or hold
        segments: list[tuple[float, float, float, float, float]] = []
        t, v, s = 0.0, 0.0, 0.0
        for target, hold in [*steps, (0.0, 0.0)]:
            ramp = 1.5 * abs(target - v) / accel
            if ramp > 0:
                segments.append((t, ramp, v, target, s))
                s += ramp * (v + target) / 2
                t += ramp
            v = target
            if hold > 0:
                segments.append((t, hold, v, v, s))
                s += v * hold
                t += hold
        self.segments = segments
        self.duration = t
        along = [self._at(self.duration * k / 400)[0] for k in range(401)]
        self.extent = (min(along), max(along))

    def _at(self, t: float) -> tuple[float, float, float]:
        """Distance, speed and acceleration along the axis at ``t``."""
        if not self.segments:
            return 0.0, 0.0, 0.0
        t = max(0.0, min(t, self.duration))
        for t0, d, va, vb, s0 in self.segments:
            if t <= t0 + d:
                tau = (t - t0) / d
                s, integral, ds = _smooth(tau)
                return (s0 + va * d * tau + (vb - va) * d * integral, va + (vb - va) * s,
                        (vb - va) * ds / d)
        return self.segments[-1][4], 0.0, 0.0   # not reached: t <= duration

    def sample(self, t: float) -> Sample:
        """The velocity (and nominal position) ``t`` s after the start."""
        s_at, v_at, a_at = self._at(t)
        return Sample(self.start + self.axis * s_at, self.axis * v_at, self.axis * a_at,
                      self.yaw, mode=MODE_VELOCITY)


class Chain:
    """Pieces one after the other; done once the last finite piece has ended."""

    def __init__(self, pieces: Iterable[Piece]):
        """Keep the pieces with a positive duration (the last one always)."""
        items = list(pieces)
        kept = [p for p in items[:-1] if p.duration > 0] + items[-1:]
        self.pieces = kept
        self.duration = float(sum(p.duration for p in kept))
        self.max_accel = max((p.max_accel for p in kept), default=0.0)

    def sample(self, t: float) -> Sample:
        """The sample ``t`` s after the start of the chain (``done`` after the end)."""
        t0 = 0.0
        for piece in self.pieces:
            if t < t0 + piece.duration:
                return piece.sample(t - t0)
            t0 += piece.duration
        last = self.pieces[-1].sample(self.pieces[-1].duration)
        return dataclasses.replace(last, done=True)

    @property
    def end(self) -> Sample:
        """The last sample (for finite chains)."""
        return self.sample(self.duration + 1.0)


@dataclasses.dataclass(frozen=True)
class TrajectoryParams:
    """Sizes, speeds and timings of the trajectories (SI units; defaults fit a 3.4 m room)."""

    hover_height: float = 1.0        # [m] altitude of take-off, hover and waypoints
    climb_speed: float = 0.5         # [m/s] take-off
    land_speed: float = 0.4          # [m/s] landing descent
    cruise_speed: float = 0.5        # [m/s] lines between waypoints
    accel: float = 1.0               # [m/s^2] ramps of lines, shuttles, steps
    brake_accel: float = 1.0         # [m/s^2] peak deceleration when a state starts
    dwell: float = 1.0               # [s] at each waypoint
    corner_dwell: float = 0.5        # [s] at rectangle corners and shuttle ends
    compass_radius: float = 1.0      # [m] N, E, S, W points from the origin
    figure8_x: float = 1.2           # [m] half length A of the figure-eight (along x)
    figure8_y: float = 0.6           # [m] half width B (along y)
    figure8_period: float = 10.0     # [s] one figure-eight at cruise phase rate
    curve_cycles: int = 1            # figure-eight and circle repetitions
    curve_ramp: float = 2.0          # [s] phase ramp at both ends of the curves
    circle_radius: float = 0.8       # [m]
    circle_period: float = 8.0       # [s]
    rectangle_x: float = 2.0         # [m] side along x
    rectangle_y: float = 1.2         # [m] side along y
    rectangle_speed: float = 0.6     # [m/s]
    shuttle_length: float = 2.6      # [m] end to end
    shuttle_speed: float = 0.8       # [m/s] constant-speed legs
    shuttle_cycles: int = 2          # across and back
    step_speed: float = 0.5          # [m/s] velocity-step amplitude
    step_time: float = 2.0           # [s] each step held
    yaw_rate: float = 0.5            # [rad/s] waypoint turns
    fit_margin: float = 0.1          # [m] patterns stay this far inside the fence

    def __post_init__(self) -> None:
        """Refuse non-positive speeds and sizes (ValueError naming the field)."""
        may_be_zero = ('fit_margin', 'dwell', 'corner_dwell')
        for f in dataclasses.fields(self):
            value = getattr(self, f.name)
            ok = value >= 0 if f.name in may_be_zero else value > 0
            if not (ok and math.isfinite(value)):
                need = 'non-negative' if f.name in may_be_zero else 'positive'
                raise ValueError(f'trajectory parameter {f.name} = {value} must be {need}')
        if self.curve_ramp > self.curve_cycles * min(self.figure8_period, self.circle_period):
            raise ValueError('curve_ramp must not exceed curve_cycles x the curve periods')


def fit_start(start: ArrayLike, rel_lo: ArrayLike, rel_hi: ArrayLike, box: Box,
              margin: float) -> tuple[FloatArray, bool]:
    """Move ``start`` so that ``start + [rel_lo, rel_hi]`` lies ``margin`` inside ``box``.

    Returns the moved start and whether the pattern fits at all (if not, it
    is centred in the box on that axis and the fence will clip it).
    """
    p = np.asarray(vec3(start))
    lo, hi = np.asarray(vec3(rel_lo)), np.asarray(vec3(rel_hi))
    fits = True
    for i in range(3):
        low = box[i][0] + margin - lo[i]
        high = box[i][1] - margin - hi[i]
        if low <= high:
            p[i] = min(high, max(low, p[i]))
        else:
            fits = False
            p[i] = 0.5 * (box[i][0] + box[i][1]) - 0.5 * (lo[i] + hi[i])
    return p, fits


@dataclasses.dataclass(frozen=True)
class Waypoint:
    """A point of a waypoint file: NED position [m], optional heading and dwell."""

    position: Vec3
    yaw: float | None = None         # [rad]; None = keep the heading
    dwell: float | None = None       # [s]; None = the file's or the default dwell
    speed: float | None = None       # [m/s] of the line to this point


class WaypointError(ValueError):
    """A waypoint file could not be used (the message names the entry and the reason)."""


def _number(value: object, where: str) -> float:
    if isinstance(value, bool) or not isinstance(value, int | float):
        raise WaypointError(f'{where}: expected a number, got {value!r}')
    if not math.isfinite(float(value)):
        raise WaypointError(f'{where}: not finite')
    return float(value)


def parse_waypoints(text: str) -> tuple[tuple[Waypoint, ...], float | None, float | None]:
    """Parse a waypoint YAML document: (waypoints, default speed, default dwell).

    Format (NED metres, z negative = above the origin)::

        speed: 0.5          # optional, m/s
        dwell: 1.0          # optional, s at each point
        waypoints:
          - [1.0, 0.0, -1.0]                       # x, y, z
          - {x: 0.0, y: 1.0, z: -1.2, yaw_deg: 90, dwell: 2.0, speed: 0.3}

    Raises:
        WaypointError: on a YAML error, a missing or empty list, a bad entry.
    """
    try:
        doc = yaml.safe_load(text)
    except yaml.YAMLError as error:
        raise WaypointError(f'not valid YAML: {error}'.splitlines()[0]) from None
    if not isinstance(doc, dict) or 'waypoints' not in doc:
        raise WaypointError('expected a mapping with a "waypoints" list')
    unknown = set(doc) - {'waypoints', 'speed', 'dwell'}
    if unknown:
        raise WaypointError(f'unknown key(s) {sorted(unknown)}: use waypoints, speed, dwell')
    speed = _number(doc['speed'], 'speed') if 'speed' in doc else None
    dwell = _number(doc['dwell'], 'dwell') if 'dwell' in doc else None
    if speed is not None and speed <= 0:
        raise WaypointError('speed must be positive')
    if dwell is not None and dwell < 0:
        raise WaypointError('dwell must not be negative')
    items = doc['waypoints']
    if not isinstance(items, list) or not items:
        raise WaypointError('"waypoints" must be a non-empty list')
    out: list[Waypoint] = []
    for n, item in enumerate(items):
        where = f'waypoint {n}'
        if isinstance(item, list):
            if len(item) != 3:
                raise WaypointError(f'{where}: expected [x, y, z], got {len(item)} values')
            out.append(Waypoint(tuple(_number(v, where) for v in item)))  # type: ignore[arg-type]
            continue
        if not isinstance(item, dict):
            raise WaypointError(f'{where}: expected [x, y, z] or a mapping')
        unknown = set(item) - {'x', 'y', 'z', 'yaw_deg', 'dwell', 'speed'}
        if unknown:
            raise WaypointError(f'{where}: unknown key(s) {sorted(unknown)}')
        missing = [k for k in 'xyz' if k not in item]
        if missing:
            raise WaypointError(f'{where}: missing {", ".join(missing)}')
        position = tuple(_number(item[k], f'{where}.{k}') for k in 'xyz')
        yaw = math.radians(_number(item['yaw_deg'], f'{where}.yaw_deg')) \
            if 'yaw_deg' in item else None
        wp_dwell = _number(item['dwell'], f'{where}.dwell') if 'dwell' in item else None
        wp_speed = _number(item['speed'], f'{where}.speed') if 'speed' in item else None
        if wp_dwell is not None and wp_dwell < 0:
            raise WaypointError(f'{where}.dwell must not be negative')
        if wp_speed is not None and wp_speed <= 0:
            raise WaypointError(f'{where}.speed must be positive')
        out.append(Waypoint(position, yaw, wp_dwell, wp_speed))  # type: ignore[arg-type]
    return tuple(out), speed, dwell


def _clamp_into(p: ArrayLike, box: Box, margin: float) -> FloatArray:
    q = np.asarray(vec3(p))
    for i in range(3):
        lo, hi = box[i][0] + margin, box[i][1] - margin
        q[i] = min(hi, max(lo, q[i])) if lo <= hi else 0.5 * (box[i][0] + box[i][1])
    return q


@dataclasses.dataclass(frozen=True)
class Plan:
    """A state's trajectory and how it was fitted into the fence."""

    chain: Chain
    fits: bool = True       # False: the pattern is larger than the fence (it gets clipped)
    moved: float = 0.0      # [m] how far the pattern's start was moved to fit the fence


class Planner:
    """Builds the :class:`Plan` of each state from the last setpoint (position, velocity)."""

    def __init__(self, params: TrajectoryParams, box: Box, hard_accel: float = 5.0):
        """Plan inside ``box`` (the geofence, NED).

        Patterns are fitted inside it and brakes stop in it, decelerating at up
        to ``hard_accel`` [m/s^2] when ``brake_accel`` is not enough.
        """
        self.p = params
        self.box = box
        self.hard_accel = max(hard_accel, params.brake_accel)
        self.floor_z = box[2][1]

    @property
    def hover_z(self) -> float:
        """NED z of the hover height."""
        return -self.p.hover_height

    def _brake(self, p0: ArrayLike, v0: ArrayLike, yaw: float) -> Brake:
        return Brake(p0, v0, yaw, self.p.brake_accel, self.box, self.hard_accel)

    def hover(self, p0: ArrayLike, v0: ArrayLike, yaw: float) -> Plan:
        """Brake, then hold where the braking ends."""
        brake = self._brake(p0, v0, yaw)
        return Plan(Chain([brake, Hold(brake.end, yaw)]))

    def hold_pose(self, p0: ArrayLike, v0: ArrayLike, yaw: float, pose: ArrayLike) -> Plan:
        """Brake, then a line to ``pose`` [m], hold there."""
        brake = self._brake(p0, v0, yaw)
        target = _clamp_into(pose, self.box, 0.0)
        return Plan(Chain([brake, Line(brake.end, target, yaw, self.p.cruise_speed,
                                       self.p.accel), Hold(target, yaw)]))

    def land(self, p0: ArrayLike, v0: ArrayLike, yaw: float) -> Plan:
        """Brake, then descend at ``land_speed`` to the floor and push."""
        brake = self._brake(p0, v0, yaw)
        return Plan(Chain([brake, Descend(brake.end, yaw, self.p.land_speed, self.p.accel,
                                          self.floor_z)]))

    def takeoff(self, p0: ArrayLike, v0: ArrayLike, yaw: float) -> Plan:
        """Brake (if moving), then a vertical line to the hover height; finite."""
        brake = self._brake(p0, v0, yaw)
        top = brake.end.copy()
        top[2] = self.hover_z
        top = _clamp_into(top, self.box, 0.0)
        return Plan(Chain([brake, Line(brake.end, top, yaw, self.p.climb_speed,
                                       self.p.accel)]))

    def compass(self, p0: ArrayLike, v0: ArrayLike, yaw: float) -> Plan:
        """N, E, S, W at ``compass_radius`` from the origin, then the origin; hover height."""
        r, z = self.p.compass_radius, self.hover_z
        points = [(r, 0.0, z), (0.0, r, z), (-r, 0.0, z), (0.0, -r, z), (0.0, 0.0, z)]
        return self._through(p0, v0, yaw, [Waypoint(p) for p in points], None, None)

    def waypoints(self, p0: ArrayLike, v0: ArrayLike, yaw: float,
                  points: Sequence[Waypoint], speed: float | None = None,
                  dwell: float | None = None) -> Plan:
        """Lines through ``points`` (clamped into the fence) with turns and dwells."""
        return self._through(p0, v0, yaw, points, speed, dwell)

    def _through(self, p0: ArrayLike, v0: ArrayLike, yaw: float, points: Sequence[Waypoint],
                 speed: float | None, dwell: float | None) -> Plan:
        brake = self._brake(p0, v0, yaw)
        pieces: list[Piece] = [brake]
        here, heading = brake.end, yaw
        for wp in points:
            target = _clamp_into(wp.position, self.box, 0.0)
            pieces.append(Line(here, target, heading, wp.speed or speed or self.p.cruise_speed,
                               self.p.accel))
            if wp.yaw is not None:
                pieces.append(Turn(target, heading, wp.yaw, self.p.yaw_rate, self.p.yaw_rate))
                heading = wp.yaw
            wait = wp.dwell if wp.dwell is not None else (
                dwell if dwell is not None else self.p.dwell)
            pieces.append(Hold(target, heading, wait))
            here = target
        return Plan(Chain(pieces))

    def _fitted(self, p0: ArrayLike, v0: ArrayLike, yaw: float, rel_lo: ArrayLike,
                rel_hi: ArrayLike, speed: float) -> tuple[list[Piece], FloatArray, bool, float]:
        """Brake, then a line to the start moved to fit the pattern inside the fence."""
        brake = self._brake(p0, v0, yaw)
        start, fits = fit_start(brake.end, rel_lo, rel_hi, self.box, self.p.fit_margin)
        moved = float(np.linalg.norm(start - brake.end))
        return [brake, Line(brake.end, start, yaw, speed, self.p.accel)], start, fits, moved

    def figure_eight(self, p0: ArrayLike, v0: ArrayLike, yaw: float) -> Plan:
        """The figure-eight about the (fitted) start, ``curve_cycles`` times; fits?"""
        a, b = self.p.figure8_x, self.p.figure8_y
        pieces, start, fits, moved = self._fitted(p0, v0, yaw, (-a, -b, 0.0), (a, b, 0.0),
                                           self.p.cruise_speed)
        curve = PhaseCurve(start, figure_eight_shape(a, b), yaw, self.p.figure8_period,
                           self.p.curve_cycles, self.p.curve_ramp, math.hypot(a, 2 * b),
                           math.hypot(a, 4 * b))
        return Plan(Chain([*pieces, curve]), fits, moved)

    def circle(self, p0: ArrayLike, v0: ArrayLike, yaw: float) -> Plan:
        """The circle through the (fitted) start, centre ``radius`` to the south."""
        r = self.p.circle_radius
        pieces, start, fits, moved = self._fitted(p0, v0, yaw, (-2 * r, -r, 0.0), (0.0, r, 0.0),
                                           self.p.cruise_speed)
        curve = PhaseCurve(start, circle_shape(r), yaw, self.p.circle_period,
                           self.p.curve_cycles, self.p.curve_ramp, r, r)
        return Plan(Chain([*pieces, curve]), fits, moved)

    def rectangle(self, p0: ArrayLike, v0: ArrayLike, yaw: float) -> Plan:
        """Corners start, +x, +x +y, +y and back to the start."""
        a, b, v = self.p.rectangle_x, self.p.rectangle_y, self.p.rectangle_speed
        pieces, start, fits, moved = self._fitted(p0, v0, yaw, (0.0, 0.0, 0.0), (a, b, 0.0),
                                           self.p.cruise_speed)
        corners = [start + np.array(c) for c in ((a, 0, 0), (a, b, 0), (0, b, 0), (0, 0, 0))]
        here = start
        for corner in corners:
            pieces += [Line(here, corner, yaw, v, self.p.accel),
                       Hold(corner, yaw, self.p.corner_dwell)]
            here = corner
        return Plan(Chain(pieces), fits, moved)

    def shuttle(self, p0: ArrayLike, v0: ArrayLike, yaw: float, axis: int) -> Plan:
        """Across and back along ``axis`` (0 = x, 1 = y) at ``shuttle_speed``."""
        half = self.p.shuttle_length / 2
        e = np.zeros(3)
        e[axis] = 1.0
        pieces, centre, fits, moved = self._fitted(p0, v0, yaw, -half * e, half * e,
                                            self.p.cruise_speed)
        near, far = centre - half * e, centre + half * e
        v, acc, dwell = self.p.shuttle_speed, self.p.accel, self.p.corner_dwell
        pieces += [Line(centre, near, yaw, self.p.cruise_speed, acc), Hold(near, yaw, dwell)]
        for _ in range(self.p.shuttle_cycles):
            pieces += [Line(near, far, yaw, v, acc), Hold(far, yaw, dwell),
                       Line(far, near, yaw, v, acc), Hold(near, yaw, dwell)]
        pieces.append(Line(near, centre, yaw, self.p.cruise_speed, acc))
        return Plan(Chain(pieces), fits, moved)

    def velocity_steps(self, p0: ArrayLike, v0: ArrayLike, yaw: float, axis: int) -> Plan:
        """Velocity-mode steps +v, 0, -v, 0 along ``axis`` (0 = x, 1 = y)."""
        e = np.zeros(3)
        e[axis] = 1.0
        v, hold = self.p.step_speed, self.p.step_time
        steps = VelocitySteps((0.0, 0.0, 0.0), e, yaw, [(v, hold), (0.0, hold), (-v, hold),
                                                        (0.0, hold)], self.p.accel)
        lo, hi = steps.extent
        pieces, start, fits, moved = self._fitted(p0, v0, yaw, lo * e, hi * e, self.p.cruise_speed)
        steps = VelocitySteps(start, e, yaw, [(v, hold), (0.0, hold), (-v, hold), (0.0, hold)],
                              self.p.accel)
        return Plan(Chain([*pieces, steps]), fits, moved)

