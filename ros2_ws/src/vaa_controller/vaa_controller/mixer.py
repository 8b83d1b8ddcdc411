"""X-quadrotor mixer with saturation priorities: thrust and roll/pitch before yaw.

Allocation (FRD body, PX4 X order: 0 front-right CCW, 1 rear-left CCW,
2 front-left CW, 3 rear-right CW), motor i at (x_i, y_i) with spin s_i
(+1 CCW): ``[T, tau_x, tau_y, tau_z] = A f`` with rows
``(1, ...), (-y_i), (x_i), (s_i k_m)`` (the same physics as vaa_sim, written
here again on purpose). ``f = A^-1 [T, tau]``.

When a motor would leave ``[f_min, f_max]``:
1. yaw is given up first: the yaw torque is scaled down (to zero if needed);
2. then roll/pitch and thrust are kept by shifting the collective thrust
   inside the band the roll/pitch differential needs, but upwards by at most
   ``raise_max`` (10 %) of the request: more thrust than asked for to win
   torque ("air mode") is what bounces a landing vehicle back up and flips
   it on the ground, so thrust ranks above roll/pitch;
3. if roll/pitch does not fit about that collective, it is scaled down.
The returned flags say which of these happened (ControllerStatus.saturation).
"""

from __future__ import annotations

import dataclasses

import numpy as np

from vaa_common import codes

SATURATION_THRUST = codes.ControllerStatus.SATURATION_THRUST
SATURATION_TILT = codes.ControllerStatus.SATURATION_TILT
SATURATION_MOTOR = codes.ControllerStatus.SATURATION_MOTOR
SATURATION_YAW = codes.ControllerStatus.SATURATION_YAW


@dataclasses.dataclass(frozen=True)
class MixerGeometry:
    """Rotor positions [m] (FRD), spin (+1 CCW seen from above), moment coefficient [m]."""

    rotor_x: tuple[float, float, float, float] = (0.13, -0.13, 0.13, -0.13)
    rotor_y: tuple[float, float, float, float] = (0.22, -0.22, -0.22, 0.22)
    rotor_spin: tuple[int, int, int, int] = (1, 1, -1, -1)
    moment_coefficient: float = 0.016
    min_thrust: float = 0.0                 # [N] per motor
    max_thrust: float = 10.34               # [N] per motor
    raise_max: float = 0.1                  # [-] collective raise allowed for roll/pitch


class Mixer:
    """Torque/thrust -> per-motor thrust with saturation priorities."""

    def __init__(self, geometry: MixerGeometry | None = None):
        """Precompute the allocation and its inverse."""
        g = geometry or MixerGeometry()
        if not g.min_thrust < g.max_thrust:
            raise ValueError('need min_thrust < max_thrust')
        self.g = g
        self.a = np.array([[1.0] * 4, [-y for y in g.rotor_y], list(g.rotor_x),
                           [s * g.moment_coefficient for s in g.rotor_spin]])
        self.a_inv = np.linalg.inv(self.a)

    def mix(self, thrust: float, torque_frd) -> tuple[np.ndarray, int]:
        """Per-motor thrusts [N] and the SATURATION_* flags for T [N] and torque [N m]."""
        g = self.g
        lo, hi = g.min_thrust, g.max_thrust
        flags = 0
        base = self.a_inv[:, 0] * thrust
        rp = self.a_inv[:, 1] * torque_frd[0] + self.a_inv[:, 2] * torque_frd[1]
        yaw = self.a_inv[:, 3] * torque_frd[2]
        f = base + rp + yaw
        if f.min() >= lo - 1e-12 and f.max() <= hi + 1e-12:
            return f, flags
        # 1. give up yaw: the largest scale k in [0, 1] keeping base + rp + k yaw in range
        k = 1.0
        for i in range(4):
            if yaw[i] > 0 and base[i] + rp[i] + yaw[i] > hi:
                k = min(k, max(0.0, (hi - base[i] - rp[i]) / yaw[i]))
            elif yaw[i] < 0 and base[i] + rp[i] + yaw[i] < lo:
                k = min(k, max(0.0, (lo - base[i] - rp[i]) / yaw[i]))
        if k < 1.0:
            flags |= SATURATION_YAW
        f = base + rp + k * yaw
        if f.min() >= lo - 1e-12 and f.max() <= hi + 1e-12:
            return f, flags | SATURATION_MOTOR
        # 2. keep roll/pitch: shift the collective into the band rp allows (limited raise)
        diff = rp + k * yaw
        per_motor = thrust / 4.0
        ceiling = min(hi, per_motor * (1.0 + g.raise_max))
        shift = min(max(per_motor, lo - diff.min()), hi - diff.max(), ceiling)
        shift = max(shift, lo)
        flags |= SATURATION_MOTOR | (SATURATION_THRUST if abs(shift - per_motor) > 1e-12 else 0)
        f = shift + diff
        if f.min() >= lo - 1e-12 and f.max() <= hi + 1e-12:
            return f, flags
        # 3. roll/pitch does not fit about that collective: scale it down
        scale = 1.0
        for d in diff:
            if d > 0:
                scale = min(scale, (hi - shift) / d)
            elif d < 0:
                scale = min(scale, (lo - shift) / d)
        flags |= SATURATION_TILT
        return np.minimum(np.maximum(shift + max(0.0, scale) * diff, lo), hi), flags
