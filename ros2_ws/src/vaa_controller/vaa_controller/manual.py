"""Manual flight from RC sticks (Sec. 4 of the paper, last paragraph; pure logic).

Channel mapping (vaa_msgs/RcInput, 0-based, each in [-1, 1]):

Index (paper channel): what it does with attitude sticks (MODE_MANUAL) /
with velocity sticks (MODE_MANUAL_VELOCITY):

* 0 (1, roll, +1 right): roll phi_d = +tilt_max / v_y^d in {C} = +velocity_max (right)
* 1 (2, pitch, +1 forward): pitch theta_d = -tilt_max (nose down) / v_x^d in {C} =
  +velocity_max (forward)
* 2 (3, throttle, -1 idle): thrust T_d / thrust T_d (the paper keeps T on channel 3)
* 3 (4, yaw, +1 clockwise): yaw rate / yaw rate (the heading psi follows)
* 4 (5, mode switch): < 0 manual, >= 0 autonomous (the paper's channel 5)
* 5 (6, stick-mode switch): < 0 attitude sticks, >= 0 velocity sticks

Thrust: ``T_d = (throttle + 1) / 2 * thrust_full``; the default
``thrust_full = 2 m g`` puts hover at the centre of the stick. A deadband
around the centre of the roll, pitch and yaw sticks reads as zero. In
velocity-stick mode the vertical axis is not velocity controlled: the pilot
flies the thrust, the controller the horizontal velocity in the heading
frame {C} (x forward-level, y right-level) and the heading.
"""

from __future__ import annotations

import dataclasses
import math

CH_ROLL, CH_PITCH, CH_THROTTLE, CH_YAW, CH_MODE, CH_STICK_MODE = 0, 1, 2, 3, 4, 5


@dataclasses.dataclass(frozen=True)
class ManualParams:
    """Full-stick values and the RC timeout."""

    tilt_max: float = math.radians(30.0)       # [rad] full roll/pitch stick
    yaw_rate_max: float = math.radians(120.0)  # [rad/s] full yaw stick
    velocity_max: float = 2.0                  # [m/s] full stick in velocity mode
    thrust_full: float = 29.42                 # [N] collective at full throttle (2 m g)
    deadband: float = 0.05                     # [-] of the centred sticks
    rc_timeout: float = 0.5                    # [s] older RC -> RC lost

    def __post_init__(self) -> None:
        """Validate positive full-stick values, a deadband below 0.5, a positive timeout."""
        if not (0 < self.tilt_max < math.pi / 2 and self.yaw_rate_max > 0
                and self.velocity_max > 0 and self.thrust_full > 0
                and 0 <= self.deadband < 0.5 and self.rc_timeout > 0):
            raise ValueError(f'invalid manual-mode parameters: {self}')


@dataclasses.dataclass(frozen=True)
class ManualCommand:
    """What the sticks ask for."""

    velocity_sticks: bool                     # False: attitude sticks
    roll: float = 0.0                         # [rad] attitude sticks
    pitch: float = 0.0                        # [rad] attitude sticks (FRD: + nose up)
    velocity_c: tuple[float, float] = (0.0, 0.0)   # [m/s] (forward, right) in {C}
    yaw_rate: float = 0.0                     # [rad/s] about NED down
    thrust: float = 0.0                       # [N]


def _stick(value: float, deadband: float) -> float:
    value = max(-1.0, min(1.0, float(value)))
    if abs(value) <= deadband:
        return 0.0
    return math.copysign((abs(value) - deadband) / (1.0 - deadband), value)


def channels_valid(channels) -> bool:
    """Whether the first six channels are finite numbers (a broken receiver is not a pilot)."""
    return len(channels) >= 6 and all(math.isfinite(float(c)) for c in channels[:6])


def manual_selected(channels) -> bool:
    """Channel 5 (index 4) below zero selects manual flight."""
    return float(channels[CH_MODE]) < 0.0


def throttle(channels) -> float:
    """The throttle stick in [-1, 1] (-1 = idle)."""
    return max(-1.0, min(1.0, float(channels[CH_THROTTLE])))


def command_from_sticks(channels, p: ManualParams) -> ManualCommand:
    """Map valid RC channels to a manual command (module docstring table)."""
    roll = _stick(channels[CH_ROLL], p.deadband)
    pitch = _stick(channels[CH_PITCH], p.deadband)
    yaw = _stick(channels[CH_YAW], p.deadband)
    thrust = (throttle(channels) + 1.0) / 2.0 * p.thrust_full
    if float(channels[CH_STICK_MODE]) >= 0.0:
        return ManualCommand(True, velocity_c=(pitch * p.velocity_max, roll * p.velocity_max),
                             yaw_rate=yaw * p.yaw_rate_max, thrust=thrust)
    return ManualCommand(False, roll=roll * p.tilt_max, pitch=-pitch * p.tilt_max,
                         yaw_rate=yaw * p.yaw_rate_max, thrust=thrust)


def quaternion_from_euler(roll: float, pitch: float, yaw: float) -> tuple[float, ...]:
    """Q (FRD -> NED, w >= 0) of Z-Y-X Euler angles [rad]: yaw, then pitch, then roll."""
    cr, sr = math.cos(roll / 2), math.sin(roll / 2)
    cp, sp = math.cos(pitch / 2), math.sin(pitch / 2)
    cy, sy = math.cos(yaw / 2), math.sin(yaw / 2)
    q = (cy * cp * cr + sy * sp * sr, cy * cp * sr - sy * sp * cr,
         cy * sp * cr + sy * cp * sr, sy * cp * cr - cy * sp * sr)
    return q if q[0] >= 0 else tuple(-v for v in q)
