"""The one module that converts between NED/FRD and ENU/FLU (REP 103).

Pure numpy; no ROS imports. Quaternions are numpy arrays ``(w, x, y, z)``
and a quaternion ``q_a_b`` rotates vectors from frame b into frame a:
``v_a = q_a_b * v_b * conj(q_a_b)``, i.e. ``R_a_b @ v_b``.

Frames:
    NED: x north, y east, z down (world {A} of the paper, PX4).
    ENU: x east, y north, z up (REP 103 ``map``).
    FRD: x forward, y right, z down (body {B}).
    FLU: x forward, y left, z up (REP 103 ``base_link``).

Vectors: NED <-> ENU swaps x and y and negates z; FRD <-> FLU negates y and
z. Both maps are their own inverse. Orientations:
``q_enu_flu = q_enu_ned * q_ned_frd * q_frd_flu``.
"""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import ArrayLike, NDArray

FloatArray = NDArray[np.float64]

_SQRT_HALF = math.sqrt(0.5)

#: Rotation NED -> ENU (180 deg about the horizontal axis (1, 1, 0)/sqrt 2), (w, x, y, z).
Q_ENU_NED: FloatArray = np.array([0.0, _SQRT_HALF, _SQRT_HALF, 0.0])
#: Rotation FLU -> FRD (180 deg about x), (w, x, y, z). Equal to its own inverse up to sign.
Q_FRD_FLU: FloatArray = np.array([0.0, 1.0, 0.0, 0.0])



class FrameError(ValueError):
    """A vector or quaternion could not be converted (wrong shape, not finite, zero norm)."""


def _vec3(v: ArrayLike) -> tuple[float, float, float]:
    try:
        if len(v) != 3:  # type: ignore[arg-type]
            raise FrameError(f'expected a 3-vector, got {len(v)} values')  # type: ignore[arg-type]
        return float(v[0]), float(v[1]), float(v[2])  # type: ignore[index]
    except TypeError:
        raise FrameError(f'expected a 3-vector, got {v!r}') from None


def _quat(q: ArrayLike) -> FloatArray:
    a = np.asarray(q, dtype=np.float64)
    if a.shape != (4,):
        raise FrameError(f'expected a quaternion (w, x, y, z), got shape {a.shape}')
    if not np.all(np.isfinite(a)):
        raise FrameError(f'quaternion is not finite: {a}')
    n = float(np.linalg.norm(a))
    if n < 1e-9:
        raise FrameError('quaternion has zero norm')
    return a / n


def ned_to_enu(v_ned: ArrayLike) -> FloatArray:
    """Convert a world vector from NED to ENU (any unit): swap x and y, negate z."""
    x, y, z = _vec3(v_ned)
    return np.array((y, x, -z))


def enu_to_ned(v_enu: ArrayLike) -> FloatArray:
    """Convert a world vector from ENU to NED (any unit): swap x and y, negate z."""
    x, y, z = _vec3(v_enu)
    return np.array((y, x, -z))


def frd_to_flu(v_frd: ArrayLike) -> FloatArray:
    """Convert a body vector from FRD to FLU (any unit): negate y and z."""
    x, y, z = _vec3(v_frd)
    return np.array((x, -y, -z))


def flu_to_frd(v_flu: ArrayLike) -> FloatArray:
    """Convert a body vector from FLU to FRD (any unit): negate y and z."""
    x, y, z = _vec3(v_flu)
    return np.array((x, -y, -z))


def _swap_frames(q: ArrayLike) -> FloatArray:
    """``Q_ENU_NED * q * Q_FRD_FLU`` in closed form, canonical (``w >= 0``).

    With ``Q_ENU_NED = s (0, 1, 1, 0)``, ``s = sqrt(1/2)``, and
    ``Q_FRD_FLU = (0, 1, 0, 0)``, the product of ``(w, x, y, z)`` is
    ``s (-(w + z), -(x + y), y - x, z - w)``. Both constant rotations are
    their own inverse up to sign, so the same map converts back.
    """
    try:
        if len(q) != 4:  # type: ignore[arg-type]
            raise ValueError
        w, x, y, z = float(q[0]), float(q[1]), float(q[2]), float(q[3])  # type: ignore[index]
    except (TypeError, ValueError):
        raise FrameError(f'expected a quaternion (w, x, y, z), got {q!r}') from None
    n = math.sqrt(w * w + x * x + y * y + z * z)
    if not math.isfinite(n):
        raise FrameError(f'quaternion is not finite: {q!r}')
    if n < 1e-9:
        raise FrameError('quaternion has zero norm')
    k = _SQRT_HALF / n
    out = (-(w + z) * k, -(x + y) * k, (y - x) * k, (z - w) * k)
    if out[0] < 0.0:
        out = (-out[0], -out[1], -out[2], -out[3])
    return np.array(out)


def q_ned_frd_to_q_enu_flu(q_ned_frd: ArrayLike) -> FloatArray:
    """Convert an attitude FRD->NED to the REP 103 attitude FLU->ENU (``w >= 0``)."""
    return _swap_frames(q_ned_frd)


def q_enu_flu_to_q_ned_frd(q_enu_flu: ArrayLike) -> FloatArray:
    """Convert a REP 103 attitude FLU->ENU to the attitude FRD->NED (``w >= 0``)."""
    return _swap_frames(q_enu_flu)
