"""The one touchdown rule: low thrust, and (on the estimate) a small vertical speed."""

from vaa_controller.touchdown import (
    TOUCHDOWN_SPEED,
    TOUCHDOWN_THRUST_FRACTION,
    on_ground,
    thrust_below_touchdown,
)

HOVER = 14.7


def test_thrust_below_seventy_percent_of_hover_is_too_low_to_fly():
    assert TOUCHDOWN_THRUST_FRACTION == 0.7
    assert thrust_below_touchdown(0.69 * HOVER, HOVER)
    assert not thrust_below_touchdown(0.71 * HOVER, HOVER)


def test_on_ground_needs_both_low_thrust_and_a_vertical_speed_under_0_15_m_s():
    assert TOUCHDOWN_SPEED == 0.15
    assert on_ground(0.5 * HOVER, HOVER, 0.1) and on_ground(0.5 * HOVER, HOVER, -0.1)
    assert not on_ground(0.5 * HOVER, HOVER, 0.2)           # still descending
    assert not on_ground(0.9 * HOVER, HOVER, 0.0)           # thrust holds it up


def test_the_attitude_only_landing_uses_the_same_thrust_rule():
    from vaa_controller.fallback import AttitudeOnlyLanding

    landing = AttitudeOnlyLanding(1.5, 0.5, 0.5, 41.0)
    landing.seed((1.0, 0.0, 0.0, 0.0), (0.0, 0.0, 0.0), (0, 0, 0), (0, 0, 0))
    landing.command(0.005)                                   # engaged
    landing.thrust = 0.69 * HOVER
    assert landing.landed(HOVER)
    landing.thrust = 0.71 * HOVER
    assert not landing.landed(HOVER)
