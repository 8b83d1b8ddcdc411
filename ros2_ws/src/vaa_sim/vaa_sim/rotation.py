"""Quaternion and rotation helpers of the simulator (its own math, on purpose).

The simulator does not share rotation code with the estimator or the
controller, so that a sign or frame bug there cannot cancel out against the
same bug here. Quaternions are numpy ``(w, x, y, z)``; ``q`` rotates body FRD
vectors into world NED: ``v_ned = R(q) V_frd``.
"""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import NDArray

Array = NDArray[np.float64]


def rotation_matrix(q: Array) -> Array:
    """Rotation matrix R (body -> world) of the unit quaternion q = (w, x, y, z)."""
    w, x, y, z = q
    xx, yy, zz = x * x, y * y, z * z
    xy, xz, yz = x * y, x * z, y * z
    wx, wy, wz = w * x, w * y, w * z
    return np.array([
        [1.0 - 2.0 * (yy + zz), 2.0 * (xy - wz), 2.0 * (xz + wy)],
        [2.0 * (xy + wz), 1.0 - 2.0 * (xx + zz), 2.0 * (yz - wx)],
        [2.0 * (xz - wy), 2.0 * (yz + wx), 1.0 - 2.0 * (xx + yy)],
    ])


def multiply(a: Array, b: Array) -> Array:
    """Hamilton product a * b."""
    aw, ax, ay, az = a
    bw, bx, by, bz = b
    return np.array([
        aw * bw - ax * bx - ay * by - az * bz,
        aw * bx + ax * bw + ay * bz - az * by,
        aw * by - ax * bz + ay * bw + az * bx,
        aw * bz + ax * by - ay * bx + az * bw,
    ])


def exp_rotation(rotvec: Array) -> Array:
    """Unit quaternion of a rotation vector (axis * angle, rad)."""
    angle = math.sqrt(float(rotvec[0] ** 2 + rotvec[1] ** 2 + rotvec[2] ** 2))
    if angle < 1e-12:
        return np.array([1.0, 0.5 * rotvec[0], 0.5 * rotvec[1], 0.5 * rotvec[2]])
    s = math.sin(0.5 * angle) / angle
    return np.array([math.cos(0.5 * angle), s * rotvec[0], s * rotvec[1], s * rotvec[2]])


def integrate_body_rate(q: Array, omega_frd: Array, dt: float) -> Array:
    """Attitude after rotating at the constant body rate omega for dt (exact on SO(3))."""
    out = multiply(q, exp_rotation(omega_frd * dt))
    return out / math.sqrt(float(out @ out))


def from_yaw(yaw: float) -> Array:
    """Level attitude with heading yaw (rad, about NED down, 0 = north)."""
    return np.array([math.cos(0.5 * yaw), 0.0, 0.0, math.sin(0.5 * yaw)])


def yaw_of(q: Array) -> float:
    """Heading of q (rad): the angle of the body x axis projected on the NED plane."""
    w, x, y, z = q
    return math.atan2(2.0 * (w * z + x * y), 1.0 - 2.0 * (y * y + z * z))


def cross(a, b) -> Array:
    """Cross product of two 3-vectors (numpy's np.cross costs ~15 us on tiny arrays)."""
    return np.array([a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2],
                     a[0] * b[1] - a[1] * b[0]])
