"""Rotations with numpy (and the matrix -> quaternion step the float code shares).

The one home of the project's rotation math (issue 15): ``vaa_common.so3`` has
the same operations on plain floats for the estimator's 200 Hz loop; this
module has the numpy forms the controller and the tools use. Quaternions are
``(w, x, y, z)`` (Hamilton), ``q_a_b`` rotates frame-b vectors into frame a,
``v_a = R(q_a_b) v_b``. Frame conversions (NED/ENU, FRD/FLU) are in
``vaa_common.frames``. Deliberately independent copies, so that a bug here
cannot cancel against them: the simulator's ``vaa_sim.rotation`` (it makes the
truth) and ``vaa_tools.evaluate``'s vectorised helpers (they score against it).
"""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import ArrayLike

from vaa_common.frames import FloatArray, _quat, _vec3


def matrix_to_quaternion(r) -> tuple[float, float, float, float]:
    """(w, x, y, z) with w >= 0 of a row-major 9-sequence R (Shepperd's method)."""
    r00, r01, r02, r10, r11, r12, r20, r21, r22 = r
    trace = r00 + r11 + r22
    if trace > 0.0:
        s = 2.0 * math.sqrt(1.0 + trace)
        q = (0.25 * s, (r21 - r12) / s, (r02 - r20) / s, (r10 - r01) / s)
    elif r00 > r11 and r00 > r22:
        s = 2.0 * math.sqrt(1.0 + r00 - r11 - r22)
        q = ((r21 - r12) / s, 0.25 * s, (r01 + r10) / s, (r02 + r20) / s)
    elif r11 > r22:
        s = 2.0 * math.sqrt(1.0 + r11 - r00 - r22)
        q = ((r02 - r20) / s, (r01 + r10) / s, 0.25 * s, (r12 + r21) / s)
    else:
        s = 2.0 * math.sqrt(1.0 + r22 - r00 - r11)
        q = ((r10 - r01) / s, (r02 + r20) / s, (r12 + r21) / s, 0.25 * s)
    n = math.sqrt(q[0] * q[0] + q[1] * q[1] + q[2] * q[2] + q[3] * q[3])
    q = (q[0] / n, q[1] / n, q[2] / n, q[3] / n)
    return q if q[0] >= 0.0 else (-q[0], -q[1], -q[2], -q[3])


def cross(a: ArrayLike, b: ArrayLike) -> FloatArray:
    """Cross product ``a x b`` of two 3-vectors (any frame, any unit; both in one frame).

    ``np.cross`` spends about 25 us on argument handling for two 3-vectors;
    the controller takes several per 200 Hz step. This costs about 2 us.
    """
    a0, a1, a2 = _vec3(a)
    b0, b1, b2 = _vec3(b)
    return np.array((a1 * b2 - a2 * b1, a2 * b0 - a0 * b2, a0 * b1 - a1 * b0))


def quat_multiply(q1: ArrayLike, q2: ArrayLike) -> FloatArray:
    """Hamilton product ``q1 * q2`` of two ``(w, x, y, z)`` quaternions."""
    w1, x1, y1, z1 = np.asarray(q1, dtype=np.float64)
    w2, x2, y2, z2 = np.asarray(q2, dtype=np.float64)
    return np.array([
        w1 * w2 - x1 * x2 - y1 * y2 - z1 * z2,
        w1 * x2 + x1 * w2 + y1 * z2 - z1 * y2,
        w1 * y2 - x1 * z2 + y1 * w2 + z1 * x2,
        w1 * z2 + x1 * y2 - y1 * x2 + z1 * w2,
    ])


def quat_canonical(q: ArrayLike) -> FloatArray:
    """Return the unit quaternion with ``w >= 0`` that represents the same rotation."""
    u = _quat(q)
    return -u if u[0] < 0.0 else u


def rotation_matrix(q) -> FloatArray:
    """R of a unit ``(w, x, y, z)`` quaternion, unchecked (a 200 Hz controller's form).

    Not normalised and not validated: a NaN quaternion gives a NaN matrix (the
    controller's estimate checks come before it); see :func:`quat_to_rotmat`.
    """
    w, x, y, z = q
    return np.array([[1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)],
                     [2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)],
                     [2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)]])


def quat_to_rotmat(q: ArrayLike) -> FloatArray:
    """Rotation matrix ``R_a_b`` of a quaternion ``q_a_b``, normalised first.

    Raises:
        FrameError: if it is not 4 finite numbers of non-zero norm.
    """
    return rotation_matrix(_quat(q))


def yaw_of_quaternion(q) -> float:
    """Heading [rad] of an FRD->NED ``(w, x, y, z)`` quaternion.

    The body x axis projected on the horizontal plane, from north, positive
    clockwise seen from above (ZYX yaw).
    """
    w, x, y, z = (float(q[0]), float(q[1]), float(q[2]), float(q[3]))
    return math.atan2(2.0 * (w * z + x * y), 1.0 - 2.0 * (y * y + z * z))
