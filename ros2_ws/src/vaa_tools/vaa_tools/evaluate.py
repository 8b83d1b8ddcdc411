"""Independent evaluation of attitude, velocity, wind and bias estimates against truth.

The estimator's bag (``/uav/estimator/state``, vaa_msgs/EstimatorState) is
compared with the simulator's ground truth (``/sim/truth``, vaa_msgs/SimTruth)
of the same flight. Both are read with ``rosbags`` (no rclpy, no message
packages), and the rotation math here is this module's own: it shares no
frame or rotation code with ``vaa_common`` or the estimator, so a sign or
convention bug there cannot cancel out against the same bug here.

Conventions (docs/FRAMES.md): world NED, body FRD; numpy quaternions are
``(w, x, y, z)`` (the transforms3d order, Hamilton product), ROS quaternion
fields are ``(x, y, z, w)``; ``q_ned_frd`` rotates FRD vectors into NED,
``v_ned = R(q) V_frd``. The vectorised helpers below (``quat_multiply``,
``quat_to_matrix``, ...) are tested against ``transforms3d.quaternions``.

Errors, per aligned sample (``R`` = true, ``R^`` = estimated rotation):

- tilt: the angle between the body down axes in the world, ``R^ e3`` and ``R e3``
  (a heading error turns a tilted body's down axis too: for a filter with no
  heading reference, ``heading_free_tilt`` instead takes the angle between the
  directions of gravity in body axes, ``R^T e3`` and ``R^^T e3``, which no
  rotation about the vertical changes);
- yaw: the heading of the body x axis projected on the horizontal plane,
  ``atan2((R^ e1)_y, (R^ e1)_x) - atan2((R e1)_y, (R e1)_x)``, wrapped to [-180, 180);
- attitude: the rotation angle of ``q^-1 q_true``, ``2 atan2(|v|, |w|)``;
- vectors: the Euclidean norm of ``estimate - truth`` (wind: its horizontal part).

Every ``*_rms`` metric is the root mean square of one of these over the samples
kept; a field the estimate does not have (NaN, as in the attitude-only
baseline) gives NaN.

A reference that is not truth (``/reference/odom``, nav_msgs/Odometry: the
autopilot's own estimate in an imported flight log, map ENU / base_link FLU)
is read by :func:`load_reference` into a :class:`Trajectory`; its REP 103
frames are converted with ``vaa_common.frames`` (the project's one conversion
module), and it is scored by :mod:`vaa_tools.compare`. The truth path above
keeps its own rotation code.
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Callable, Iterable, Sequence
from pathlib import Path
from typing import Any

import numpy as np
from rosbags.highlevel import AnyReader, AnyReaderError
from rosbags.rosbag2 import ReaderError
from rosbags.serde import SerdeError

from vaa_common.frames import FrameError, enu_to_ned, flu_to_frd, q_enu_flu_to_q_ned_frd

#: Topics and types read.
TRUTH_TOPIC = '/sim/truth'
TRUTH_TYPE = 'vaa_msgs/msg/SimTruth'
ESTIMATE_TOPIC = '/uav/estimator/state'
ESTIMATE_TYPE = 'vaa_msgs/msg/EstimatorState'
#: The autopilot's own estimate in an imported flight bag (a reference, not truth).
REFERENCE_TOPIC = '/reference/odom'
REFERENCE_TYPE = 'nav_msgs/msg/Odometry'

#: An estimate stamp within this of a truth stamp uses that truth sample as is [ns].
MATCH_TOLERANCE_NS = 500_000

_NS_PER_S = 1_000_000_000


class EvaluationError(Exception):
    """A bag or topic cannot be evaluated (missing, unreadable, empty, wrong type)."""


# --------------------------------------------------------------------------- quaternions
def quat_normalize(q: np.ndarray) -> np.ndarray:
    """Unit quaternions ``(..., 4)``; a zero quaternion becomes NaN."""
    q = np.asarray(q, dtype=float)
    with np.errstate(invalid='ignore', divide='ignore'):
        return q / np.linalg.norm(q, axis=-1, keepdims=True)


def quat_conjugate(q: np.ndarray) -> np.ndarray:
    """Conjugate ``(w, -x, -y, -z)`` (the inverse of a unit quaternion), shape ``(..., 4)``."""
    q = np.asarray(q, dtype=float)
    return q * np.array([1.0, -1.0, -1.0, -1.0])


def quat_multiply(p: np.ndarray, q: np.ndarray) -> np.ndarray:
    """Hamilton product ``p q`` of quaternions ``(..., 4)`` (broadcasting), ``(w, x, y, z)``."""
    p = np.asarray(p, dtype=float)
    q = np.asarray(q, dtype=float)
    pw, px, py, pz = np.moveaxis(p, -1, 0)
    qw, qx, qy, qz = np.moveaxis(q, -1, 0)
    return np.stack([
        pw * qw - px * qx - py * qy - pz * qz,
        pw * qx + px * qw + py * qz - pz * qy,
        pw * qy - px * qz + py * qw + pz * qx,
        pw * qz + px * qy - py * qx + pz * qw,
    ], axis=-1)


def quat_to_matrix(q: np.ndarray) -> np.ndarray:
    """Rotation matrices ``(..., 3, 3)`` of unit quaternions ``(..., 4)``: ``v_a = R v_b``."""
    w, x, y, z = np.moveaxis(np.asarray(q, dtype=float), -1, 0)
    return np.stack([
        np.stack([1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)], -1),
        np.stack([2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)], -1),
        np.stack([2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)], -1),
    ], axis=-2)


def quat_to_euler_zyx(q: np.ndarray) -> np.ndarray:
    """(yaw, pitch, roll) [rad] of unit quaternions ``(..., 4)``: R = Rz(yaw) Ry(pitch) Rx(roll).

    Pitch in [-pi/2, pi/2]; for plots only (the metrics never use Euler angles).
    """
    r = quat_to_matrix(q)
    yaw = np.arctan2(r[..., 1, 0], r[..., 0, 0])
    pitch = -np.arcsin(np.clip(r[..., 2, 0], -1.0, 1.0))
    roll = np.arctan2(r[..., 2, 1], r[..., 2, 2])
    return np.stack([yaw, pitch, roll], axis=-1)


def quat_angle(q: np.ndarray) -> np.ndarray:
    """Rotation angle [rad] in [0, pi] of unit quaternions ``(..., 4)`` (sign-invariant)."""
    q = np.asarray(q, dtype=float)
    return 2.0 * np.arctan2(np.linalg.norm(q[..., 1:], axis=-1), np.abs(q[..., 0]))


def quat_slerp(q0: np.ndarray, q1: np.ndarray, s: np.ndarray) -> np.ndarray:
    """Spherical linear interpolation from ``q0`` (s = 0) to ``q1`` (s = 1) along the short arc.

    Args:
        q0: Unit quaternions ``(N, 4)``.
        q1: Unit quaternions ``(N, 4)``.
        s: Fractions ``(N,)``, usually in [0, 1].

    Returns:
        Unit quaternions ``(N, 4)``.
    """
    q0 = np.asarray(q0, dtype=float)
    q1 = np.asarray(q1, dtype=float)
    s = np.asarray(s, dtype=float)[..., None]
    dot = np.sum(q0 * q1, axis=-1, keepdims=True)
    q1 = np.where(dot < 0.0, -q1, q1)
    dot = np.clip(np.abs(dot), -1.0, 1.0)
    theta = np.arccos(dot)
    sin_theta = np.sin(theta)
    small = sin_theta < 1e-9
    safe = np.where(small, 1.0, sin_theta)
    w0 = np.where(small, 1.0 - s, np.sin((1.0 - s) * theta) / safe)
    w1 = np.where(small, s, np.sin(s * theta) / safe)
    return quat_normalize(w0 * q0 + w1 * q1)


def attitude_errors(q_true: np.ndarray, q_est: np.ndarray, heading_free_tilt: bool = False
                    ) -> tuple[np.ndarray, ...]:
    """Per-sample tilt, yaw and full attitude errors [deg] of ``q_ned_frd`` arrays ``(N, 4)``.

    Args:
        q_true: True attitudes ``(N, 4)``, ``(w, x, y, z)``.
        q_est: Estimated attitudes ``(N, 4)``.
        heading_free_tilt: Tilt as the angle between the directions of
            gravity in body axes (rows 3 of the matrices) instead of between
            the body down axes in NED: unchanged by any heading error.

    Returns:
        ``(tilt, yaw, angle)``: tilt in [0, 180], the angle between the body
        down axes in NED (or the gravity directions in body axes); yaw in
        [-180, 180), estimated minus true heading of the body x axis projected
        horizontally; angle in [0, 180], of ``q_est^-1 q_true``.
    """
    q_true = quat_normalize(q_true)
    q_est = quat_normalize(q_est)
    r_true = quat_to_matrix(q_true)
    r_est = quat_to_matrix(q_est)
    if heading_free_tilt:
        down_true, down_est = r_true[..., 2, :], r_est[..., 2, :]
    else:
        down_true, down_est = r_true[..., :, 2], r_est[..., :, 2]
    tilt = np.arctan2(np.linalg.norm(np.cross(down_est, down_true), axis=-1),
                      np.sum(down_est * down_true, axis=-1))
    heading_true = np.arctan2(r_true[..., 1, 0], r_true[..., 0, 0])
    heading_est = np.arctan2(r_est[..., 1, 0], r_est[..., 0, 0])
    yaw = wrap_deg(np.degrees(heading_est - heading_true))
    angle = quat_angle(quat_multiply(quat_conjugate(q_est), q_true))
    return np.degrees(tilt), yaw, np.degrees(angle)


def wrap_deg(angle_deg: np.ndarray) -> np.ndarray:
    """Wrap angles [deg] to [-180, 180)."""
    return np.mod(np.asarray(angle_deg, dtype=float) + 180.0, 360.0) - 180.0


# --------------------------------------------------------------------------- records
@dataclasses.dataclass(frozen=True)
class Truth:
    """Ground truth of one simulated flight, one row per ``/sim/truth`` message (200 Hz).

    Attributes:
        stamp_ns: Header stamps [ns since the Unix epoch], ascending, ``(N,)`` int64.
        t: The same stamps [s since the Unix epoch], ``(N,)``.
        position_ned: Centre-of-mass position [m] NED, ``(N, 3)``.
        velocity_ned: Ground velocity [m/s] NED, ``(N, 3)``.
        q_ned_frd: Attitude FRD -> NED, ``(w, x, y, z)``, ``(N, 4)``.
        wind_ned: Wind at the vehicle [m/s] NED, ``(N, 3)``.
        velocity_air_frd: Air-relative velocity [m/s] FRD, ``R^T (v - wind)``, ``(N, 3)``.
        gyro_bias_frd: Gyroscope bias [rad/s] FRD, ``(N, 3)``.
        accel_bias_frd: Accelerometer bias [m/s^2] FRD, ``(N, 3)``.
        drag_coefficient: Rotor-drag coefficient c [s/m], ``(N,)``.
    """

    stamp_ns: np.ndarray
    t: np.ndarray
    position_ned: np.ndarray
    velocity_ned: np.ndarray
    q_ned_frd: np.ndarray
    wind_ned: np.ndarray
    velocity_air_frd: np.ndarray
    gyro_bias_frd: np.ndarray
    accel_bias_frd: np.ndarray
    drag_coefficient: np.ndarray

    def __len__(self) -> int:
        """Number of samples."""
        return len(self.stamp_ns)


@dataclasses.dataclass(frozen=True)
class Estimates:
    """Estimator outputs, one row per ``EstimatorState`` message (NaN where a field is absent).

    Attributes:
        stamp_ns: Header stamps [ns since the Unix epoch] (the IMU sample times), ``(N,)``.
        t: The same stamps [s since the Unix epoch], ``(N,)``.
        q_ned_frd: ``attitude``, FRD -> NED, ``(w, x, y, z)``, ``(N, 4)``.
        q_body_filter: ``attitude_body_filter`` (R1), ``(N, 4)``.
        q_inertial_filter: ``attitude_inertial_filter`` (R2), ``(N, 4)``.
        velocity_body_frd: V1 [m/s] FRD, air-relative, ``(N, 3)``.
        velocity_world_ned: v2 [m/s] NED, ground velocity, ``(N, 3)``.
        wind_ned: W [m/s] NED, ``(N, 3)``.
        gyro_bias: b1w [rad/s] FRD, ``(N, 3)``.
        accel_bias: b1a [m/s^2] FRD, ``(N, 3)``.
        initialized: Whether the attitude has been initialised, ``(N,)`` bool.
        inertial_aiding: Whether velocity aiding was in use, ``(N,)`` bool.
        drag_coefficient: c [s/m], ``(N,)``.
    """

    stamp_ns: np.ndarray
    t: np.ndarray
    q_ned_frd: np.ndarray
    q_body_filter: np.ndarray
    q_inertial_filter: np.ndarray
    velocity_body_frd: np.ndarray
    velocity_world_ned: np.ndarray
    wind_ned: np.ndarray
    gyro_bias: np.ndarray
    accel_bias: np.ndarray
    initialized: np.ndarray
    inertial_aiding: np.ndarray
    drag_coefficient: np.ndarray

    def __len__(self) -> int:
        """Number of samples."""
        return len(self.stamp_ns)


@dataclasses.dataclass(frozen=True)
class Trajectory:
    """A reference trajectory in NED/FRD: the autopilot's estimate, or the truth.

    Attributes:
        stamp_ns: Header stamps [ns], ascending, ``(N,)`` int64.
        position_ned: Position [m] NED, ``(N, 3)``.
        velocity_ned: Ground velocity [m/s] NED, ``(N, 3)``.
        q_ned_frd: Attitude FRD -> NED, ``(w, x, y, z)``, unit, ``(N, 4)``.
        is_truth: Whether this is the simulator's truth (else a reference, not truth).
        dropped: Messages left out because a value was not finite or the
            quaternion not a rotation.
        resets: ``(stamp [ns], size [deg])`` of each jump the autopilot made to
            its own estimate (``vaa.import.reference_resets``; EKF2's in-flight
            yaw alignments, changes of primary instance): the reference was
            about that far off before it.
    """

    stamp_ns: np.ndarray
    position_ned: np.ndarray
    velocity_ned: np.ndarray
    q_ned_frd: np.ndarray
    is_truth: bool = False
    dropped: int = 0
    resets: tuple[tuple[int, float], ...] = ()

    def __len__(self) -> int:
        """Number of samples."""
        return len(self.stamp_ns)


def trajectory_of_truth(truth: Truth) -> Trajectory:
    """The truth's position, velocity and attitude as a :class:`Trajectory` (``is_truth``)."""
    return Trajectory(truth.stamp_ns, truth.position_ned, truth.velocity_ned, truth.q_ned_frd,
                      is_truth=True)


# --------------------------------------------------------------------------- bag reading
def read_messages(bag_dir: str | Path, topic: str, msgtype: str | None = None
                  ) -> list[tuple[int, Any]]:
    """Read and decode every message of one topic of a rosbag2 bag.

    Uses ``rosbags.highlevel.AnyReader``, which decodes from the message
    definitions embedded in the bag, so custom ``vaa_msgs`` types need no
    registration.

    Args:
        bag_dir: The bag directory (``metadata.yaml`` + MCAP).
        topic: The topic, e.g. ``/sim/truth``.
        msgtype: Expected ``pkg/msg/Type``; ``None`` accepts any.

    Returns:
        ``(header stamp [ns], message)`` pairs sorted by stamp (stable).

    Raises:
        EvaluationError: If the bag is missing or unreadable, the topic has no
            messages or another type.
    """
    path = Path(bag_dir)
    if not (path / 'metadata.yaml').is_file():
        raise EvaluationError(f'{path}: not a rosbag2 bag directory (no metadata.yaml)')
    out: list[tuple[int, Any]] = []
    try:
        with AnyReader([path]) as reader:
            conns = [c for c in reader.connections if c.topic == topic]
            if not conns:
                raise EvaluationError(f'{path} has no topic {topic}')
            for conn in conns:
                if msgtype is not None and conn.msgtype != msgtype:
                    raise EvaluationError(
                        f'{path}: {topic} is {conn.msgtype}, expected {msgtype}')
            for conn, _, raw in reader.messages(connections=conns):
                msg = reader.deserialize(raw, conn.msgtype)
                stamp = msg.header.stamp
                out.append((stamp.sec * _NS_PER_S + stamp.nanosec, msg))
    except (AnyReaderError, ReaderError, SerdeError, OSError) as exc:
        raise EvaluationError(f'{path}: cannot read the bag: {exc}') from None
    if not out:
        raise EvaluationError(f'{path} has no {topic} messages')
    out.sort(key=lambda item: item[0])
    return out


def _vec(v: Any) -> tuple[float, float, float]:
    return (v.x, v.y, v.z)


def _quat(q: Any) -> tuple[float, float, float, float]:
    """ROS ``(x, y, z, w)`` fields -> numpy order ``(w, x, y, z)``."""
    return (q.w, q.x, q.y, q.z)


def _columns(rows: list[tuple[int, Any]], getters: dict[str, Callable[[Any], Any]],
             ) -> dict[str, np.ndarray]:
    """One array per getter over the decoded messages, plus ``stamp_ns`` and ``t``."""
    stamp_ns = np.array([s for s, _ in rows], dtype=np.int64)
    cols: dict[str, np.ndarray] = {'stamp_ns': stamp_ns, 't': stamp_ns * 1e-9}
    for name, get in getters.items():
        cols[name] = np.array([get(m) for _, m in rows])
    return cols


def load_truth(bag_dir: str | Path, topic: str = TRUTH_TOPIC) -> Truth:
    """Load the simulator's ground truth (``/sim/truth``, vaa_msgs/SimTruth, NED/FRD).

    Args:
        bag_dir: A bag written by ``vaa sim``.
        topic: The truth topic.

    Returns:
        The truth arrays, sorted by stamp, quaternions normalised.

    Raises:
        EvaluationError: If the bag or the topic is missing or unreadable.
    """
    cols = _columns(read_messages(bag_dir, topic, TRUTH_TYPE), {
        'position_ned': lambda m: _vec(m.position),
        'velocity_ned': lambda m: _vec(m.velocity),
        'q_ned_frd': lambda m: _quat(m.attitude),
        'wind_ned': lambda m: _vec(m.wind),
        'velocity_air_frd': lambda m: _vec(m.velocity_air_body),
        'gyro_bias_frd': lambda m: _vec(m.gyro_bias),
        'accel_bias_frd': lambda m: _vec(m.accel_bias),
        'drag_coefficient': lambda m: float(m.drag_coefficient),
    })
    cols['q_ned_frd'] = quat_normalize(cols['q_ned_frd'])
    return Truth(**cols)


def load_estimates(bag_dir: str | Path, topic: str = ESTIMATE_TOPIC) -> Estimates:
    """Load estimator outputs (vaa_msgs/EstimatorState, NED/FRD).

    Args:
        bag_dir: A bag holding the estimator's output.
        topic: The estimate topic.

    Returns:
        The estimate arrays, sorted by stamp, quaternions normalised.

    Raises:
        EvaluationError: If the bag or the topic is missing or unreadable.
    """
    cols = _columns(read_messages(bag_dir, topic, ESTIMATE_TYPE), {
        'q_ned_frd': lambda m: _quat(m.attitude),
        'q_body_filter': lambda m: _quat(m.attitude_body_filter),
        'q_inertial_filter': lambda m: _quat(m.attitude_inertial_filter),
        'velocity_body_frd': lambda m: _vec(m.velocity_body),
        'velocity_world_ned': lambda m: _vec(m.velocity_world),
        'wind_ned': lambda m: _vec(m.wind_world),
        'gyro_bias': lambda m: _vec(m.gyro_bias),
        'accel_bias': lambda m: _vec(m.accel_bias),
        'initialized': lambda m: bool(m.initialized),
        'inertial_aiding': lambda m: bool(m.inertial_aiding),
        'drag_coefficient': lambda m: float(m.drag_coefficient),
    })
    for name in ('q_ned_frd', 'q_body_filter', 'q_inertial_filter'):
        cols[name] = quat_normalize(cols[name])
    cols['initialized'] = cols['initialized'].astype(bool)
    cols['inertial_aiding'] = cols['inertial_aiding'].astype(bool)
    return Estimates(**cols)


def _odometry_row(msg: Any) -> tuple[float, ...] | None:
    """(p_ned, q_ned_frd, V_frd) of one nav_msgs/Odometry (ENU/FLU), or None if invalid."""
    pose, twist = msg.pose.pose, msg.twist.twist
    try:
        p_ned = enu_to_ned(_vec(pose.position))
        q_ned_frd = q_enu_flu_to_q_ned_frd(_quat(pose.orientation))
        v_frd = flu_to_frd(_vec(twist.linear))
    except FrameError:
        return None
    row = (*p_ned, *q_ned_frd, *v_frd)
    return row if all(math.isfinite(x) for x in row) else None


def load_reference(bag_dir: str | Path, topic: str = REFERENCE_TOPIC) -> Trajectory:
    """Load the autopilot's estimate (nav_msgs/Odometry, map ENU / base_link FLU) as NED/FRD.

    The pose is in ``map`` ENU, the twist in ``base_link`` FLU (the ground
    velocity in body axes, the project's Odometry convention): the velocity
    is rotated into NED with the message's own attitude,
    ``v_ned = R(q_ned_frd) V_frd``. Messages with a non-finite value or a
    quaternion that is not a rotation are dropped (counted in ``dropped``).

    Args:
        bag_dir: An imported flight bag (or any bag with such Odometry).
        topic: The reference topic.

    Returns:
        The reference, sorted by stamp (``is_truth`` False).

    Raises:
        EvaluationError: If the bag or topic is missing, unreadable, of another
            type, or has no valid message.
    """
    rows = read_messages(bag_dir, topic, REFERENCE_TYPE)
    stamps: list[int] = []
    values: list[tuple[float, ...]] = []
    for stamp, msg in rows:
        row = _odometry_row(msg)
        if row is not None:
            stamps.append(stamp)
            values.append(row)
    if not values:
        raise EvaluationError(f'{bag_dir}: {topic} has no valid pose (all {len(rows)} '
                              'messages have a non-finite value or no rotation)')
    a = np.array(values, dtype=float)
    q = quat_normalize(a[:, 3:7])
    v_ned = np.einsum('nij,nj->ni', quat_to_matrix(q), a[:, 7:10])
    return Trajectory(np.array(stamps, dtype=np.int64), a[:, 0:3], v_ned, q,
                      is_truth=False, dropped=len(rows) - len(values),
                      resets=reference_resets(bag_dir))


#: metadata.yaml custom_data key of the reference's own jumps (``vaa import``).
RESETS_KEY = 'vaa.import.reference_resets'


def reference_resets(bag_dir: str | Path) -> tuple[tuple[int, float], ...]:
    """``(stamp [ns], size [deg])`` of the reference's own jumps, from the import metadata.

    The value is ``t:deg;t:deg`` with ``t`` the boot time [s] of the header stamps;
    a bag without it (or another bag) has none.
    """
    from vaa_bag import BagError, read_metadata

    try:
        text = (read_metadata(bag_dir).get('custom_data') or {}).get(RESETS_KEY, '')
    except BagError:
        return ()
    out = []
    for item in str(text).split(';'):
        try:
            t, deg = item.split(':')
            out.append((int(round(float(t) * 1e9)), float(deg)))
        except ValueError:
            continue
    return tuple(out)


# --------------------------------------------------------------------------- alignment
@dataclasses.dataclass(frozen=True)
class Aligned:
    """Truth at the estimate stamps (rows where ``valid``; NaN elsewhere).

    Attributes:
        valid: The estimate stamp lies within the truth record, ``(N,)`` bool.
        exact: A truth sample lies within 0.5 ms of the estimate stamp, ``(N,)`` bool.
        t: Estimate stamps [s] since the first truth stamp, ``(N,)``.
        truth: The truth fields at the estimate stamps (``stamp_ns``/``t`` are the estimate's).
    """

    valid: np.ndarray
    exact: np.ndarray
    t: np.ndarray
    truth: Truth


def align(truth: Truth, stamp_ns: np.ndarray) -> Aligned:
    """Truth at the given stamps: the sample itself within 0.5 ms, else interpolated.

    Vectors are interpolated linearly and attitudes by slerp between the two
    truth samples around the stamp; stamps before the first or after the
    last truth sample (by more than 0.5 ms) are not valid.

    Args:
        truth: The ground truth.
        stamp_ns: Stamps [ns since the Unix epoch], ``(N,)``.

    Returns:
        The aligned truth.
    """
    stamp_ns = np.asarray(stamp_ns, dtype=np.int64)
    ts = truth.stamp_ns
    n = len(ts)
    hi = np.clip(np.searchsorted(ts, stamp_ns, side='left'), 0, n - 1)
    lo = np.clip(hi - 1, 0, n - 1)
    d_lo = np.abs(stamp_ns - ts[lo])
    d_hi = np.abs(stamp_ns - ts[hi])
    nearest = np.where(d_lo <= d_hi, lo, hi)
    exact = np.minimum(d_lo, d_hi) <= MATCH_TOLERANCE_NS
    inside = (stamp_ns >= ts[0]) & (stamp_ns <= ts[-1])
    valid = exact | inside
    lo = np.where(exact, nearest, lo)
    hi = np.where(exact, nearest, hi)
    span = (ts[hi] - ts[lo]).astype(float)
    s = np.where(span > 0, (stamp_ns - ts[lo]) / np.where(span > 0, span, 1.0), 0.0)
    s = np.clip(s, 0.0, 1.0)

    def lerp(a: np.ndarray) -> np.ndarray:
        sv = s.reshape((-1,) + (1,) * (a.ndim - 1))
        out = (1.0 - sv) * a[lo] + sv * a[hi]
        out[~valid] = np.nan
        return out

    q = quat_slerp(truth.q_ned_frd[lo], truth.q_ned_frd[hi], s)
    q[~valid] = np.nan
    fields = {f.name: lerp(getattr(truth, f.name)) for f in dataclasses.fields(truth)
              if f.name not in ('stamp_ns', 't', 'q_ned_frd')}
    at = Truth(stamp_ns=stamp_ns, t=stamp_ns * 1e-9, q_ned_frd=q, **fields)
    t_rel = (stamp_ns - ts[0]) * 1e-9
    return Aligned(valid=valid, exact=exact & valid, t=t_rel, truth=at)


# --------------------------------------------------------------------------- metrics
#: Keys of :func:`metrics`, in display order.
METRIC_KEYS = (
    'samples', 'tilt_rms_deg', 'max_tilt_deg', 'yaw_rms_deg', 'max_yaw_deg', 'attitude_rms_deg',
    'velocity_world_rms', 'velocity_body_rms', 'wind_horizontal_rms', 'gyro_bias_rms',
    'accel_bias_rms', 'drag_coefficient_rms',
)


def _rms(err: np.ndarray) -> float:
    return float(np.sqrt(np.mean(np.square(err)))) if err.size else math.nan


def _norm_err(est: np.ndarray, true: np.ndarray) -> np.ndarray:
    return np.linalg.norm(est - true, axis=-1)


def _in_windows(t: np.ndarray, windows: Iterable[tuple[float, float]] | None) -> np.ndarray:
    if windows is None:
        return np.ones(t.shape, dtype=bool)
    keep = np.zeros(t.shape, dtype=bool)
    for w_start, w_end in windows:
        keep |= (t >= w_start) & (t < w_end)
    return keep


def metrics(truth: Truth, est: Estimates, start: float = 10.0, end: float | None = None,
            windows: Sequence[tuple[float, float]] | None = None,
            heading_free_tilt: bool = False) -> dict[str, float]:
    """Error statistics of the estimates against the truth.

    A sample counts if it is initialised, lies within the truth record, its
    time since the first truth stamp is in ``[start, end)`` and, when
    ``windows`` is given, in at least one of them. To evaluate the body or
    inertial filter's attitude instead of ``attitude``, pass
    ``dataclasses.replace(est, q_ned_frd=est.q_body_filter)``.

    Args:
        truth: The ground truth.
        est: The estimates.
        start: Start of the evaluation interval [s since the first truth stamp].
        end: Its end [s], exclusive; ``None`` = the end of the record.
        windows: Optional ``(start, end)`` intervals [s] (half-open) that
            further restrict the samples to their union.
        heading_free_tilt: See :func:`attitude_errors` (for a filter without
            a heading reference).

    Returns:
        ``samples`` (count), ``tilt_rms_deg``, ``max_tilt_deg``, ``yaw_rms_deg``,
        ``max_yaw_deg`` (largest absolute), ``attitude_rms_deg`` [deg];
        ``velocity_world_rms`` (v2 vs v), ``velocity_body_rms`` (V1 vs the true
        air velocity), ``wind_horizontal_rms`` [m/s]; ``gyro_bias_rms`` [rad/s],
        ``accel_bias_rms`` [m/s^2], ``drag_coefficient_rms`` [s/m]. NaN when
        no sample counts or the estimate lacks the field.
    """
    al = align(truth, est.stamp_ns)
    keep = al.valid & est.initialized & (al.t >= start) & _in_windows(al.t, windows)
    if end is not None:
        keep &= al.t < end
    n = int(np.count_nonzero(keep))
    out: dict[str, float] = dict.fromkeys(METRIC_KEYS, math.nan)
    out['samples'] = n
    if n == 0:
        return out
    tr = al.truth
    tilt, yaw, angle = attitude_errors(tr.q_ned_frd[keep], est.q_ned_frd[keep],
                                       heading_free_tilt)
    out['tilt_rms_deg'] = _rms(tilt)
    out['max_tilt_deg'] = float(np.max(tilt))
    out['yaw_rms_deg'] = _rms(yaw)
    out['max_yaw_deg'] = float(np.max(np.abs(yaw)))
    out['attitude_rms_deg'] = _rms(angle)
    out['velocity_world_rms'] = _rms(_norm_err(est.velocity_world_ned[keep],
                                               tr.velocity_ned[keep]))
    out['velocity_body_rms'] = _rms(_norm_err(est.velocity_body_frd[keep],
                                              tr.velocity_air_frd[keep]))
    out['wind_horizontal_rms'] = _rms(_norm_err(est.wind_ned[keep, :2], tr.wind_ned[keep, :2]))
    out['gyro_bias_rms'] = _rms(_norm_err(est.gyro_bias[keep], tr.gyro_bias_frd[keep]))
    out['accel_bias_rms'] = _rms(_norm_err(est.accel_bias[keep], tr.accel_bias_frd[keep]))
    out['drag_coefficient_rms'] = _rms(est.drag_coefficient[keep] - tr.drag_coefficient[keep])
    return out


def convergence_time(truth: Truth, est: Estimates, threshold_deg: float = 2.0,
                     what: str = 'attitude') -> float:
    """First time after which an attitude error stays below a threshold to the end.

    Uninitialised, non-finite and out-of-record samples count as above the
    threshold.

    Args:
        truth: The ground truth.
        est: The estimates.
        threshold_deg: The error bound [deg].
        what: ``'attitude'`` (full angle), ``'tilt'`` or ``'yaw'`` (absolute).

    Returns:
        The time [s since the first truth stamp] of the first sample of the
        final run of samples below the threshold; ``inf`` if the last sample
        is not below it.

    Raises:
        ValueError: If ``what`` is not one of the three.
    """
    pick = {'tilt': 0, 'yaw': 1, 'attitude': 2}
    if what not in pick:
        raise ValueError(f'what must be one of {sorted(pick)}, got {what!r}')
    al = align(truth, est.stamp_ns)
    err = np.abs(attitude_errors(al.truth.q_ned_frd, est.q_ned_frd)[pick[what]])
    below = (err < threshold_deg) & al.valid & est.initialized
    if below.size == 0 or not below[-1]:
        return math.inf
    above = np.flatnonzero(~below)
    first = 0 if above.size == 0 else int(above[-1]) + 1
    return float(al.t[first])
