"""The live status line: its text and when it is printed."""

import math

import pytest

from vaa_tools.status_line import (
    Snapshot,
    Throttle,
    change_key,
    format_line,
    quaternion_angle_deg,
)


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
