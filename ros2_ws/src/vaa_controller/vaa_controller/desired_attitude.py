"""Desired attitude from a thrust direction and a heading (Bangura et al. 2015, Remark 1).

The velocity controller fixes the desired thrust direction ``gamma`` = the
desired body z axis (down, FRD) expressed in the world frame NED,
``gamma = R_d e3``; the third degree of freedom is the heading. With the
desired heading vector ``eta = (cos psi, sin psi, 0)`` (the paper's
``R3(psi)^T e1``, the body x axis projected on the horizontal plane):

    nu  = (gamma x eta) / |gamma x eta|      (desired body y, right)
    chi = nu x gamma                         (desired body x, forward)
    R_d = [chi  nu  gamma]                   (columns; R_d^T = (chi nu gamma) by rows)

``chi`` is then ``eta`` projected onto the plane normal to ``gamma`` (the
forward axis closest to the desired heading) and ``nu`` is perpendicular to
``eta``: level thrust gives exactly the heading psi; a tilted one keeps the
body y axis horizontal-perpendicular to the heading. When ``gamma`` is (nearly)
parallel to ``eta`` (thrust pointing horizontally along the heading: a
90-degree pitch), ``gamma x eta`` vanishes; the heading is then undefined
and the previous body-right axis (or world east) is used instead, so the
result stays continuous. The quaternion is returned with ``q0 >= 0``.
"""

from __future__ import annotations

import math

from vaa_common.rotations import matrix_to_quaternion

Vec = tuple[float, float, float]

#: Below this |gamma x eta| the heading is treated as undefined (about 0.6 deg from parallel).
DEGENERATE = 1e-2


def _cross(a: Vec, b: Vec) -> Vec:
    return (a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0])


def _unit(v: Vec) -> Vec:
    n = math.sqrt(v[0] * v[0] + v[1] * v[1] + v[2] * v[2])
    if n == 0.0 or not math.isfinite(n):
        raise ValueError(f'cannot normalise {v}')
    return (v[0] / n, v[1] / n, v[2] / n)


def desired_rotation(gamma_ned: Vec, yaw: float, previous_right: Vec | None = None
                     ) -> tuple[Vec, Vec, Vec]:
    """Columns (chi, nu, gamma) of R_d: desired body x, y, z in NED (Remark 1)."""
    gamma = _unit(gamma_ned)
    eta = (math.cos(yaw), math.sin(yaw), 0.0)
    right = _cross(gamma, eta)
    n = math.sqrt(right[0] ** 2 + right[1] ** 2 + right[2] ** 2)
    if n < DEGENERATE:
        # Heading undefined: keep the previous body-right axis, made orthogonal to gamma.
        fallback = previous_right if previous_right is not None else (
            -math.sin(yaw), math.cos(yaw), 0.0)
        d = sum(f * g for f, g in zip(fallback, gamma, strict=True))
        right = (fallback[0] - d * gamma[0], fallback[1] - d * gamma[1],
                 fallback[2] - d * gamma[2])
    nu = _unit(right)
    chi = _cross(nu, gamma)
    return chi, nu, gamma


def rotation_to_quaternion(chi: Vec, nu: Vec, gamma: Vec) -> tuple[float, float, float, float]:
    """(w, x, y, z) with w >= 0 of the rotation whose columns are chi, nu, gamma."""
    return matrix_to_quaternion((chi[0], nu[0], gamma[0], chi[1], nu[1], gamma[1],
                                 chi[2], nu[2], gamma[2]))


def desired_quaternion(gamma_ned: Vec, yaw: float, previous_right: Vec | None = None
                       ) -> tuple[float, float, float, float]:
    """q_d (FRD -> NED, w >= 0) for thrust direction gamma and heading yaw [rad]."""
    return rotation_to_quaternion(*desired_rotation(gamma_ned, yaw, previous_right))
