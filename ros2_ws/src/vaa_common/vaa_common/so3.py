"""Rotations on plain floats (fast in a 200 Hz Python loop): the estimator's SO(3) math.

A rotation matrix is a 9-tuple, row major: ``R = (r00, r01, r02, r10, ...)``;
``R`` maps body FRD vectors to world NED (``v = R V``). Vectors are 3-tuples.
Quaternions at the API edge are ``(w, x, y, z)``. Small numpy arrays cost
about a microsecond per operation; these functions cost a few hundred
nanoseconds, which is what lets both coupled filters run in a fraction of
the time of an attitude-only filter written with numpy.

The numpy forms (validated, for the controller and the tools) are in
``vaa_common.rotations``. Deliberately independent copies, so that a bug here
cannot cancel out against them: the simulator's ``vaa_sim.rotation`` (the
truth) and ``vaa_tools.evaluate``'s vectorised helpers (the scoring).
"""

from __future__ import annotations

import math

from vaa_common.rotations import matrix_to_quaternion

Vec = tuple[float, float, float]
Mat = tuple[float, float, float, float, float, float, float, float, float]

IDENTITY: Mat = (1.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 1.0)


def mul_vec(r: Mat, v: Vec) -> Vec:
    """R v."""
    return (r[0] * v[0] + r[1] * v[1] + r[2] * v[2],
            r[3] * v[0] + r[4] * v[1] + r[5] * v[2],
            r[6] * v[0] + r[7] * v[1] + r[8] * v[2])


def mul_t_vec(r: Mat, v: Vec) -> Vec:
    """R^T v."""
    return (r[0] * v[0] + r[3] * v[1] + r[6] * v[2],
            r[1] * v[0] + r[4] * v[1] + r[7] * v[2],
            r[2] * v[0] + r[5] * v[1] + r[8] * v[2])


def cross(a: Vec, b: Vec) -> Vec:
    """A x b."""
    return (a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0])


def third_column(r: Mat) -> Vec:
    """R e3: the body z (down) axis in the world frame."""
    return (r[2], r[5], r[8])


def third_row(r: Mat) -> Vec:
    """R^T e3: the world down axis in the body frame."""
    return (r[6], r[7], r[8])


def exp_rotation(w: Vec) -> Mat:
    """exp([w]x) by Rodrigues' formula (w = axis * angle, rad)."""
    x, y, z = w
    theta2 = x * x + y * y + z * z
    if theta2 < 1e-4:   # below 0.01 rad the series to theta^4 is exact in double precision
        a = 1.0 - theta2 / 6.0 * (1.0 - theta2 / 20.0)
        b = 0.5 - theta2 / 24.0 * (1.0 - theta2 / 30.0)
    else:
        theta = math.sqrt(theta2)
        a, b = math.sin(theta) / theta, (1.0 - math.cos(theta)) / theta2
    return (1.0 - b * (y * y + z * z), -a * z + b * x * y, a * y + b * x * z,
            a * z + b * x * y, 1.0 - b * (x * x + z * z), -a * x + b * y * z,
            -a * y + b * x * z, a * x + b * y * z, 1.0 - b * (x * x + y * y))


def matmul(a: Mat, b: Mat) -> Mat:
    """A B."""
    return (a[0] * b[0] + a[1] * b[3] + a[2] * b[6], a[0] * b[1] + a[1] * b[4] + a[2] * b[7],
            a[0] * b[2] + a[1] * b[5] + a[2] * b[8],
            a[3] * b[0] + a[4] * b[3] + a[5] * b[6], a[3] * b[1] + a[4] * b[4] + a[5] * b[7],
            a[3] * b[2] + a[4] * b[5] + a[5] * b[8],
            a[6] * b[0] + a[7] * b[3] + a[8] * b[6], a[6] * b[1] + a[7] * b[4] + a[8] * b[7],
            a[6] * b[2] + a[7] * b[5] + a[8] * b[8])


def orthonormalize(r: Mat) -> Mat:
    """Nearest-rotation repair after many steps (Gram-Schmidt on the rows)."""
    x = (r[0], r[1], r[2])
    n = math.sqrt(x[0] ** 2 + x[1] ** 2 + x[2] ** 2)
    x = (x[0] / n, x[1] / n, x[2] / n)
    y = (r[3], r[4], r[5])
    d = x[0] * y[0] + x[1] * y[1] + x[2] * y[2]
    y = (y[0] - d * x[0], y[1] - d * x[1], y[2] - d * x[2])
    n = math.sqrt(y[0] ** 2 + y[1] ** 2 + y[2] ** 2)
    y = (y[0] / n, y[1] / n, y[2] / n)
    z = cross(x, y)
    return (x[0], x[1], x[2], y[0], y[1], y[2], z[0], z[1], z[2])


def step(r: Mat, omega_body: Vec, dt: float) -> Mat:
    """R exp([omega dt]x): integrate a body rate over dt on SO(3).

    ``matmul(r, exp_rotation(omega_body * dt))`` written out in one function, with
    the same operations in the same order (bit-identical; a test checks): it runs
    twice per estimator step, where the two calls cost about 1 us.
    """
    x, y, z = omega_body[0] * dt, omega_body[1] * dt, omega_body[2] * dt
    theta2 = x * x + y * y + z * z
    if theta2 < 1e-4:
        a = 1.0 - theta2 / 6.0 * (1.0 - theta2 / 20.0)
        b = 0.5 - theta2 / 24.0 * (1.0 - theta2 / 30.0)
    else:
        theta = math.sqrt(theta2)
        a, b = math.sin(theta) / theta, (1.0 - math.cos(theta)) / theta2
    e0, e1, e2 = 1.0 - b * (y * y + z * z), -a * z + b * x * y, a * y + b * x * z
    e3, e4, e5 = a * z + b * x * y, 1.0 - b * (x * x + z * z), -a * x + b * y * z
    e6, e7, e8 = -a * y + b * x * z, a * x + b * y * z, 1.0 - b * (x * x + y * y)
    r0, r1, r2, r3, r4, r5, r6, r7, r8 = r
    return (r0 * e0 + r1 * e3 + r2 * e6, r0 * e1 + r1 * e4 + r2 * e7,
            r0 * e2 + r1 * e5 + r2 * e8,
            r3 * e0 + r4 * e3 + r5 * e6, r3 * e1 + r4 * e4 + r5 * e7,
            r3 * e2 + r4 * e5 + r5 * e8,
            r6 * e0 + r7 * e3 + r8 * e6, r6 * e1 + r7 * e4 + r8 * e7,
            r6 * e2 + r7 * e5 + r8 * e8)


def vee_pa_product_t(a: Mat, b: Mat) -> Vec:
    """vee(Pa(A B^T)), Pa(H) = (H - H^T)/2: the small rotation taking B to A (world frame)."""
    # H_ij = (A B^T)_ij = row i of A . row j of B
    h21 = a[6] * b[3] + a[7] * b[4] + a[8] * b[5]
    h12 = a[3] * b[6] + a[4] * b[7] + a[5] * b[8]
    h02 = a[0] * b[6] + a[1] * b[7] + a[2] * b[8]
    h20 = a[6] * b[0] + a[7] * b[1] + a[8] * b[2]
    h10 = a[3] * b[0] + a[4] * b[1] + a[5] * b[2]
    h01 = a[0] * b[3] + a[1] * b[4] + a[2] * b[5]
    return (0.5 * (h21 - h12), 0.5 * (h02 - h20), 0.5 * (h10 - h01))


def quaternion_angle(p: tuple[float, float, float, float],
                     q: tuple[float, float, float, float]) -> float:
    """Rotation angle between two unit quaternions [rad], either sign of each."""
    d = abs(p[0] * q[0] + p[1] * q[1] + p[2] * q[2] + p[3] * q[3])
    return 2.0 * math.acos(min(1.0, d))


to_quaternion = matrix_to_quaternion
"""(w, x, y, z) of R with w >= 0 (Shepperd's method, vaa_common.rotations)."""


def from_quaternion(q) -> Mat:
    """R of a (w, x, y, z) quaternion (normalised first)."""
    w, x, y, z = float(q[0]), float(q[1]), float(q[2]), float(q[3])
    n = math.sqrt(w * w + x * x + y * y + z * z)
    w, x, y, z = w / n, x / n, y / n, z / n
    return (1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y),
            2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x),
            2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y))


def from_yaw_and_down(yaw: float, down_body: Vec) -> Mat:
    """The rotation whose body frame sees world-down as ``down_body`` and whose heading is yaw.

    ``down_body`` = R^T e3 (unit). Heading: the body x axis projected on the
    horizontal plane points at angle ``yaw`` from north (clockwise from above).
    """
    # Start from the tilt-only rotation with heading 0, then rotate about world down.
    d = down_body
    # Row 3 of R is d; choose row 1 (world north in body) orthogonal to d, closest to body x.
    north = (1.0 - d[0] * d[0], -d[0] * d[1], -d[0] * d[2])
    n = math.sqrt(north[0] ** 2 + north[1] ** 2 + north[2] ** 2)
    if n < 1e-6:                                   # body x points straight down or up
        north = (-d[2] * d[0], -d[2] * d[1], 1.0 - d[2] * d[2])
        n = math.sqrt(north[0] ** 2 + north[1] ** 2 + north[2] ** 2)
    north = (north[0] / n, north[1] / n, north[2] / n)
    east = cross(d, north)
    r0: Mat = (north[0], north[1], north[2], east[0], east[1], east[2], d[0], d[1], d[2])
    c, s = math.cos(yaw), math.sin(yaw)
    rz: Mat = (c, -s, 0.0, s, c, 0.0, 0.0, 0.0, 1.0)
    return matmul(rz, r0)


def yaw_of(r: Mat) -> float:
    """Heading of the body x axis projected on the horizontal plane [rad]."""
    return math.atan2(r[3], r[0])
