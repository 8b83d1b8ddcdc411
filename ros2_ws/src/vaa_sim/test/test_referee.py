"""The live simulator's referee (vaa_sim.referee.Referee): judged from the truth, no ROS."""

from __future__ import annotations

import math

import pytest

from vaa_sim.referee import POSITION_MODES, Referee, RefereeLimits, tilt_of

LEVEL = (1.0, 0.0, 0.0, 0.0)


def tilted(deg: float, axis: str = 'x') -> tuple[float, float, float, float]:
    """A unit quaternion (w, x, y, z) rotated ``deg`` about the body x or y axis."""
    h = math.radians(deg) / 2.0
    return (math.cos(h), math.sin(h), 0.0, 0.0) if axis == 'x' else (
        math.cos(h), 0.0, math.sin(h), 0.0)


def hover(ref: Referee, t0: float, t1: float, q=LEVEL, position=(0.0, 0.0, -1.0),
          velocity=(0.0, 0.0, 0.0), dt: float = 0.005) -> float:
    t = t0
    while t < t1:
        ref.truth(t, position, velocity, q, landed=False)
        t += dt
    return t


def touch_down(ref: Referee, t: float, velocity, q=LEVEL) -> None:
    """The last airborne sample with ``velocity`` and ``q``, then the first on the ground."""
    ref.truth(t, (0.0, 0.0, -0.01), velocity, q, landed=False)
    ref.truth(t + 0.005, (0.0, 0.0, 0.0), (0.0, 0.0, 0.0), LEVEL, landed=True)


def take_off(ref: Referee, t: float) -> None:
    ref.truth(t, (0.0, 0.0, 0.0), (0.0, 0.0, 0.0), LEVEL, landed=True)
    ref.truth(t + 0.005, (0.0, 0.0, -0.01), (0.0, 0.0, -0.5), LEVEL, landed=False)


def test_tilt_of_is_the_angle_between_body_down_and_world_down():
    assert tilt_of(LEVEL) == 0.0
    for deg in (5.0, 30.0, 60.0, 90.0, 179.0):
        assert math.degrees(tilt_of(tilted(deg, 'x'))) == pytest.approx(deg)
        assert math.degrees(tilt_of(tilted(deg, 'y'))) == pytest.approx(deg)
    h = math.radians(120.0) / 2.0                      # yaw alone is no tilt
    assert tilt_of((math.cos(h), 0.0, 0.0, math.sin(h))) == pytest.approx(0.0, abs=1e-12)


def test_a_new_referee_has_no_tilt_no_touchdown_and_no_tracking_and_is_safe():
    ref = Referee()
    assert ref.worst_tilt == 0.0 and math.isnan(ref.worst_tilt_t)
    assert ref.touchdowns == [] and math.isnan(ref.tracking_rms)
    assert not ref.unsafe
    assert ref.verdict() == ('safe flight: worst true tilt 0.0 deg, 0 landing(s), '
                             'tracking nan m RMS')


def test_the_worst_tilt_and_the_time_it_happened_are_kept():
    ref = Referee()
    hover(ref, 0.0, 1.0, q=tilted(5.0))
    ref.truth(1.0, (0, 0, -1), (0, 0, 0), tilted(25.0, 'y'), landed=False)
    hover(ref, 1.005, 2.0, q=tilted(10.0))
    assert math.degrees(ref.worst_tilt) == pytest.approx(25.0)
    assert ref.worst_tilt_t == 1.0
    assert not ref.unsafe
    assert 'worst true tilt 25.0 deg at 1.0 s' in ref.verdict()


def test_a_tilt_above_60_degrees_is_unsafe_and_the_verdict_says_so():
    ref = Referee()
    hover(ref, 0.0, 0.5)
    ref.truth(0.5, (0, 0, -1), (0, 0, 0), tilted(61.0), landed=False)
    assert ref.unsafe
    assert ref.contacts_outside_landing == []
    verdict = ref.verdict()
    assert verdict.startswith('UNSAFE flight: tilt beyond 60 deg')
    assert 'worst true tilt 61.0 deg at 0.5 s' in verdict


def test_a_tilt_of_59_degrees_is_not_unsafe_by_itself():
    ref = Referee()
    ref.truth(0.0, (0, 0, -1), (0, 0, 0), tilted(59.0), landed=False)
    assert not ref.unsafe


def test_a_gentle_touchdown_is_a_landing_and_the_flight_stays_safe():
    ref = Referee()
    take_off(ref, 0.0)
    hover(ref, 0.01, 5.0)
    touch_down(ref, 5.0, (0.1, 0.1, 0.4), q=tilted(3.0))
    assert len(ref.touchdowns) == 1
    down = ref.touchdowns[0]
    assert down.landing and down.t == pytest.approx(5.005)
    assert down.speed_z == pytest.approx(0.4)
    assert down.speed_xy == pytest.approx(math.hypot(0.1, 0.1))
    assert math.degrees(down.tilt) == pytest.approx(3.0)
    assert not ref.unsafe
    assert ', 1 landing(s),' in ref.verdict() and ref.verdict().startswith('safe flight')


def test_resting_on_the_ground_from_the_start_is_no_touchdown():
    ref = Referee()
    for k in range(100):
        ref.truth(k * 0.005, (0, 0, 0), (0, 0, 0), LEVEL, landed=True)
    assert ref.touchdowns == [] and not ref.unsafe


@pytest.mark.parametrize('velocity, q, why', [
    ((0.0, 0.0, 2.0), LEVEL, 'too fast down'),
    ((0.8, 0.0, 0.3), LEVEL, 'too fast sideways'),
    ((0.0, 0.0, 0.3), tilted(35.0), 'tilted'),
])
def test_a_fast_or_tilted_touchdown_is_a_contact_outside_a_landing_and_unsafe(velocity, q, why):
    ref = Referee()
    take_off(ref, 0.0)
    hover(ref, 0.01, 3.0)
    touch_down(ref, 3.0, velocity, q)
    assert len(ref.touchdowns) == 1, why
    assert not ref.touchdowns[0].landing, why
    assert ref.contacts_outside_landing == ref.touchdowns
    assert ref.unsafe, why
    verdict = ref.verdict()
    assert verdict.startswith('UNSAFE flight: 1 ground contact(s) outside a landing, the first '
                              'at 3.0 s'), verdict
    assert ', 0 landing(s),' in verdict


def test_the_landing_limits_are_inclusive_and_configurable():
    lim = RefereeLimits()
    ref = Referee()
    take_off(ref, 0.0)
    touch_down(ref, 1.0, (lim.landing_speed_xy, 0.0, lim.landing_speed_z))
    assert ref.touchdowns[-1].landing
    strict = Referee(RefereeLimits(landing_speed_z=0.2))
    take_off(strict, 0.0)
    touch_down(strict, 1.0, (0.0, 0.0, 0.3))
    assert strict.unsafe


def test_a_landing_then_a_crash_counts_both_and_the_crash_makes_it_unsafe():
    ref = Referee()
    take_off(ref, 0.0)
    hover(ref, 0.01, 2.0)
    touch_down(ref, 2.0, (0.0, 0.0, 0.3))
    take_off(ref, 3.0)
    hover(ref, 3.01, 5.0)
    touch_down(ref, 5.0, (1.5, 0.0, 3.0), q=tilted(45.0))
    assert [c.landing for c in ref.touchdowns] == [True, False]
    assert ref.unsafe
    assert 'the first at 5.0 s (3.0 m/s down, 1.5 m/s sideways, tilt 45 deg)' in ref.verdict()
    assert ', 1 landing(s),' in ref.verdict()


def test_tracking_rms_is_the_horizontal_distance_to_position_setpoints_of_modes_1_and_3():
    assert POSITION_MODES == (1, 3)
    ref = Referee()
    ref.setpoint(1, (5.0, 5.0, -1.0))                 # before any truth: not scored
    assert math.isnan(ref.tracking_rms)
    ref.truth(0.0, (1.0, 2.0, -1.0), (0, 0, 0), LEVEL, landed=False)
    ref.setpoint(1, (1.3, 2.4, -3.0))                 # 0.5 m off horizontally; z ignored
    assert ref.tracking_rms == pytest.approx(0.5)
    ref.setpoint(3, (1.0, 2.0, -1.0))                 # 0 m off
    assert ref.tracking_rms == pytest.approx(math.sqrt(0.25 / 2))
    for mode in (0, 2, 4, 5):                         # no position in these modes
        ref.setpoint(mode, (100.0, 100.0, 0.0))
    assert ref.tracking_rms == pytest.approx(math.sqrt(0.25 / 2))
    assert 'tracking 0.354 m RMS' in ref.verdict()


def test_tracking_scores_each_setpoint_against_the_latest_truth():
    ref = Referee()
    ref.truth(0.0, (0.0, 0.0, -1.0), (0, 0, 0), LEVEL, landed=False)
    ref.truth(0.005, (1.0, 0.0, -1.0), (0, 0, 0), LEVEL, landed=False)
    ref.setpoint(1, (1.0, 0.0, -1.0))
    assert ref.tracking_rms == 0.0


def test_tracking_ignores_non_finite_setpoints():
    ref = Referee()
    ref.truth(0.0, (0.0, 0.0, -1.0), (0, 0, 0), LEVEL, landed=False)
    ref.setpoint(1, (math.nan, 0.0, -1.0))
    ref.setpoint(3, (0.0, math.inf, -1.0))
    assert math.isnan(ref.tracking_rms)
    ref.setpoint(3, (0.3, 0.4, math.nan))             # z is not scored: a NaN there is fine
    assert ref.tracking_rms == pytest.approx(0.5)
    assert math.isfinite(ref.tracking_rms)
