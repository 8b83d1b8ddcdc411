"""When the controller counts the vehicle as on the ground (pure; one definition).

A thrust below ``TOUCHDOWN_THRUST_FRACTION`` of hover cannot hold the vehicle
in the air: while descending towards the ground the velocity loop lowers it
only when the ground stops the descent. The estimate path adds that the
vertical speed is below ``TOUCHDOWN_SPEED``; the attitude-only landing
(:mod:`vaa_controller.fallback`) uses the thrust alone (or the impact), since
its dead-reckoned vertical velocity drifts.
"""

from __future__ import annotations

#: [-] commanded thrust below this fraction of hover thrust counts as on the ground
TOUCHDOWN_THRUST_FRACTION = 0.7
#: [m/s] |v_down| below this (with the thrust rule) counts as on the ground
TOUCHDOWN_SPEED = 0.15


def thrust_below_touchdown(thrust_n: float, hover_thrust_n: float) -> bool:
    """Whether a collective thrust [N] is too low to fly at ``hover_thrust_n`` [N]."""
    return thrust_n < TOUCHDOWN_THRUST_FRACTION * hover_thrust_n


def on_ground(thrust_n: float, hover_thrust_n: float, v_down_m_s: float) -> bool:
    """Whether low thrust [N] and a small vertical speed [m/s, NED z] mean touchdown."""
    return thrust_below_touchdown(thrust_n, hover_thrust_n) and abs(v_down_m_s) < TOUCHDOWN_SPEED
