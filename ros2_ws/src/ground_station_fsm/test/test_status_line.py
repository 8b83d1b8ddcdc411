"""The live status line: its text and when it is printed."""

import math

import pytest

from ground_station_fsm.status_line import (
    Snapshot,
    Throttle,
    attitude_error_deg,
    change_key,
    format_line,
    quaternion_angle_deg,
    slerp,
    truth_attitude_at,
)


def roll(deg):
    """(w, x, y, z) of a rotation of ``deg`` about x."""
    half = math.radians(deg) / 2
    return (math.cos(half), math.sin(half), 0.0, 0.0)


def yaw(deg):
    half = math.radians(deg) / 2
    return (math.cos(half), 0.0, 0.0, math.sin(half))


def test_an_empty_graph_shows_dashes():
    assert format_line(Snapshot()) == '[status] fsm - | controller -'


def test_a_flying_vehicle_shows_state_mode_position_speed_and_attitude_error():
    line = format_line(Snapshot(2, 'hover', True, 2, 0, (0.5, -0.25, -1.0), (0.0, 0.3, -0.4),
                                0.123))
    assert line == ('[status] fsm 2 hover | armed AUTO_POSITION | pos N 0.50 E -0.25 alt '
                    '1.00 m | speed 0.50 m/s | att err 0.12 deg')


def test_a_failsafe_is_named():
    assert 'FAILSAFE ESTIMATOR_INVALID' in format_line(Snapshot(armed=True, control_mode=3,
                                                                failsafe=3))


def test_the_angle_between_quaternions_ignores_the_sign():
    half = math.radians(10.0) / 2
    q = (math.cos(half), math.sin(half), 0.0, 0.0)
    assert quaternion_angle_deg((1, 0, 0, 0), q) == pytest.approx(10.0)
    assert quaternion_angle_deg((1, 0, 0, 0), tuple(-c for c in q)) == pytest.approx(10.0)


def test_lines_are_throttled_and_repeated_only_on_the_heartbeat():
    th = Throttle(period=2.0, heartbeat=10.0)
    assert th.due(0.0, 'a')
    assert not th.due(1.0, 'b')            # changed, but too soon
    assert th.due(2.5, 'b')
    assert not th.due(6.0, 'b')            # unchanged
    assert th.due(12.6, 'b')               # heartbeat


def test_small_wobbles_are_not_a_change_but_a_state_change_or_a_move_is():
    still = Snapshot(0, 'idle', False, 0, 0, (0.0, 0.0, 0.0), (0.0, 0.01, 0.0), 0.12)
    wobble = Snapshot(0, 'idle', False, 0, 0, (0.01, -0.02, 0.0), (0.0, 0.02, 0.0), 0.16)
    assert change_key(still) == change_key(wobble)
    assert change_key(still) != change_key(Snapshot(1, 'takeoff', True, 2, 0, (0.0, 0.0, 0.0),
                                                    (0.0, 0.01, 0.0), 0.12))
    assert change_key(still) != change_key(Snapshot(0, 'idle', False, 0, 0, (0.0, 0.0, -0.3),
                                                    (0.0, 0.01, 0.0), 0.12))


# ---- attitude error against the low-rate truth ---------------------------------------------

def test_slerp_goes_the_short_way_at_constant_rate():
    assert slerp(roll(0), roll(20), 0.0) == pytest.approx(roll(0))
    assert slerp(roll(0), roll(20), 1.0) == pytest.approx(roll(20))
    assert slerp(roll(0), roll(20), 0.25) == pytest.approx(roll(5))
    assert slerp(roll(0), tuple(-c for c in roll(20)), 0.5) == pytest.approx(roll(10))
    assert slerp(roll(10), roll(10.001), 0.5) == pytest.approx(roll(10.0005))


def test_the_truth_is_slerped_between_the_two_samples_that_bracket_the_stamp():
    truth = [(10.00, yaw(0)), (10.05, yaw(10)), (10.10, yaw(20))]
    assert truth_attitude_at(truth, 10.065) == pytest.approx(yaw(13))
    assert truth_attitude_at(truth, 10.05) == pytest.approx(yaw(10))
    assert truth_attitude_at(truth, 9.99) is None          # before the first sample
    assert truth_attitude_at(truth, 10.11) is None         # its next sample is on its way
    assert truth_attitude_at([], 10.0) is None
    assert truth_attitude_at([(10.0, yaw(3))], 10.0) == pytest.approx(yaw(3))


def test_the_attitude_error_is_taken_at_the_estimate_stamp_not_the_nearest_sample():
    truth = [(10.00, yaw(0)), (10.05, yaw(10)), (10.10, yaw(20))]
    # a perfect estimate 15 ms after a sample: the nearest sample would say 3 deg
    assert attitude_error_deg([(10.065, yaw(13))], truth) == pytest.approx(0.0, abs=1e-5)
    assert attitude_error_deg([(10.065, yaw(13.5))], truth) == pytest.approx(0.5)


def test_the_newest_bracketed_estimate_is_scored_and_none_when_truth_brackets_none():
    truth = [(10.00, roll(0)), (10.05, roll(0))]
    estimates = [(10.00, roll(4)), (10.02, roll(2)), (10.07, roll(9))]   # the last not yet
    assert attitude_error_deg(estimates, truth) == pytest.approx(2.0)
    assert attitude_error_deg([(10.07, roll(9))], truth) is None
    assert attitude_error_deg([], truth) is None
    assert attitude_error_deg(estimates, []) is None


# ---- simulator status ----------------------------------------------------------------------

def test_the_real_time_factor_is_shown_once_the_simulator_reports_it():
    assert 'rt' not in format_line(Snapshot())
    assert format_line(Snapshot(real_time_factor=0.934)).endswith(' | rt x0.93')
    assert format_line(Snapshot(real_time_factor=math.nan)).endswith(' | rt x-')


def test_missed_periods_and_an_unsafe_verdict_are_shouted():
    lockstep = format_line(Snapshot(real_time_factor=0.5, sim_mode=1, periods_missed_recent=3))
    assert lockstep.endswith(' | rt x0.50 | LOCKSTEP TIMEOUTS 3')
    assert 'MISSED PERIODS 2' in format_line(Snapshot(sim_mode=0, periods_missed_recent=2))
    assert 'TIMEOUTS' not in format_line(Snapshot(sim_mode=1, periods_missed_recent=0))
    line = format_line(Snapshot(real_time_factor=1.0, unsafe=True,
                                unsafe_message='tilt 62 deg beyond 60 deg'))
    assert line.endswith(' | rt x1.00 | UNSAFE: tilt 62 deg beyond 60 deg')
    assert 'UNSAFE' not in format_line(Snapshot(unsafe=False, unsafe_message='lockstep engaged'))


def test_the_simulator_status_changes_the_key_coarsely():
    base = Snapshot(real_time_factor=0.98)
    assert change_key(base) == change_key(Snapshot(real_time_factor=1.01))     # jitter
    assert change_key(base) != change_key(Snapshot(real_time_factor=0.7))
    assert change_key(base) != change_key(Snapshot())                           # sim gone
    assert change_key(base) != change_key(Snapshot(real_time_factor=math.nan))
    assert change_key(Snapshot(real_time_factor=math.nan)) == change_key(
        Snapshot(real_time_factor=math.nan))                                    # nan != nan
    assert change_key(base) != change_key(Snapshot(real_time_factor=0.98, sim_mode=1,
                                                   periods_missed_recent=1))
    assert change_key(base) != change_key(Snapshot(real_time_factor=0.98, unsafe=True,
                                                   unsafe_message='tilt'))
    # the message and the mode matter only when they are shown
    assert change_key(base) == change_key(Snapshot(real_time_factor=0.98, sim_mode=1,
                                                   unsafe_message='lockstep engaged'))
