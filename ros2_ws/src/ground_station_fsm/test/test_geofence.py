"""The geofence clamps every setpoint into the box and the speed limits, and says what it did."""

from __future__ import annotations

import math

import pytest

from ground_station_fsm.geofence import Geofence, GeofenceParams
from ground_station_fsm.trajectories import (
    FRAME_HEADING,
    MODE_POSITION,
    MODE_POSITION_VELOCITY,
    MODE_VELOCITY,
    Setpoint,
)


@pytest.fixture
def fence():
    return Geofence()


def test_the_default_box_is_the_papers_lab(fence):
    assert fence.box == ((-1.7, 1.7), (-1.7, 1.7), (-1.5, -0.0))
    assert fence.contains((1.7, -1.7, -1.5)) and not fence.contains((0.0, 0.0, 0.1))


def test_a_setpoint_inside_the_fence_is_unchanged(fence):
    sp = Setpoint(MODE_POSITION_VELOCITY, position=(0.5, -0.3, -1.0), velocity=(1.0, 0.5, 0.2),
                  acceleration=(0.3, 0.0, 0.0))
    result = fence.apply(sp)
    assert result.setpoint == sp and result.clamped == ()


@pytest.mark.parametrize('position, clamped, names', [
    ((2.5, 0.0, -1.0), (1.7, 0.0, -1.0), ('position.x',)),
    ((0.0, -4.0, -1.0), (0.0, -1.7, -1.0), ('position.y',)),
    ((0.0, 0.0, -2.0), (0.0, 0.0, -1.5), ('position.z',)),
    ((0.0, 0.0, 0.4), (0.0, 0.0, 0.0), ('position.z',)),
    ((-9.0, 9.0, 1.0), (-1.7, 1.7, 0.0), ('position.x', 'position.y', 'position.z')),
])
def test_a_position_outside_is_clamped_into_the_box_per_axis(fence, position, clamped, names):
    result = fence.apply(Setpoint(MODE_POSITION, position=position))
    assert result.setpoint.position == pytest.approx(clamped)
    assert result.clamped == names


def test_the_horizontal_speed_is_scaled_keeping_its_direction(fence):
    result = fence.apply(Setpoint(MODE_POSITION_VELOCITY, position=(0, 0, -1),
                                  velocity=(3.0, 4.0, 0.0)))
    vx, vy, _ = result.setpoint.velocity
    assert math.hypot(vx, vy) == pytest.approx(3.0) and vy / vx == pytest.approx(4 / 3)
    assert result.clamped == ('velocity.xy',)


def test_the_vertical_speed_is_clamped(fence):
    result = fence.apply(Setpoint(MODE_POSITION_VELOCITY, position=(0, 0, -1),
                                  velocity=(0.0, 0.0, -2.5)))
    assert result.setpoint.velocity[2] == -1.5 and result.clamped == ('velocity.z',)


def test_on_a_face_the_velocity_and_acceleration_through_it_are_zeroed(fence):
    result = fence.apply(Setpoint(MODE_POSITION_VELOCITY, position=(2.0, 0.0, -1.0),
                                  velocity=(0.8, 0.5, 0.0), acceleration=(1.0, 0.2, 0.0)))
    assert result.setpoint.position[0] == 1.7
    assert result.setpoint.velocity == (0.0, 0.5, 0.0)
    assert result.setpoint.acceleration == (0.0, 0.2, 0.0)
    assert 'position.x' in result.clamped and 'edge.x' in result.clamped
    inward = fence.apply(Setpoint(MODE_POSITION_VELOCITY, position=(1.7, 0.0, -1.0),
                                  velocity=(-0.8, 0.0, 0.0)))
    assert inward.setpoint.velocity == (-0.8, 0.0, 0.0) and inward.clamped == ()


def test_a_trajectory_near_but_inside_a_face_is_not_slowed(fence):
    result = fence.apply(Setpoint(MODE_POSITION_VELOCITY, position=(1.6, 0.0, -1.0),
                                  velocity=(0.8, 0.0, 0.0)))
    assert result.setpoint.velocity == (0.8, 0.0, 0.0) and result.clamped == ()


def test_a_velocity_command_slows_on_the_stopping_curve_near_a_face(fence):
    for distance in (1.0, 0.5, 0.1, 0.01):
        result = fence.apply(Setpoint(MODE_VELOCITY, velocity=(2.0, 0.0, 0.0)),
                             position_ned=(1.7 - distance, 0.0, -1.0))
        allowed = math.sqrt(2 * 0.5 * distance)
        assert result.setpoint.velocity[0] == pytest.approx(allowed)
        assert 'edge.x' in result.clamped
    on_face = fence.apply(Setpoint(MODE_VELOCITY, velocity=(2.0, 1.0, 0.0)),
                          position_ned=(1.7, 0.0, -1.0))
    assert on_face.setpoint.velocity[0] == 0.0 and on_face.setpoint.velocity[1] == 1.0


def test_a_velocity_command_beyond_a_face_is_turned_back_inside(fence):
    back = math.sqrt(2 * 0.5 * 0.1)
    for asked, flown in ((-0.5, back), (0.0, back), (0.5, 0.5)):
        result = fence.apply(Setpoint(MODE_VELOCITY, velocity=(asked, 0.0, 0.0)),
                             position_ned=(-1.8, 0.0, -1.0))
        assert result.setpoint.velocity[0] == pytest.approx(flown)


def test_a_velocity_command_away_from_a_face_is_unchanged(fence):
    result = fence.apply(Setpoint(MODE_VELOCITY, velocity=(-1.0, 0.0, 0.0)),
                         position_ned=(1.69, 0.0, -1.0))
    assert result.setpoint.velocity == (-1.0, 0.0, 0.0) and result.clamped == ()


def test_a_velocity_command_without_a_position_is_only_speed_limited(fence):
    result = fence.apply(Setpoint(MODE_VELOCITY, velocity=(0.0, 0.0, 5.0)))
    assert result.setpoint.velocity == (0.0, 0.0, 1.5)


def test_the_floor_does_not_stop_a_landing_descent(fence):
    sp = Setpoint(MODE_POSITION_VELOCITY, position=(0.0, 0.0, 0.0), velocity=(0.0, 0.0, 0.4))
    assert fence.apply(sp).setpoint.velocity == (0.0, 0.0, 0.0)
    assert fence.apply(sp, landing=True).setpoint.velocity == (0.0, 0.0, 0.4)
    ceiling = Setpoint(MODE_POSITION_VELOCITY, position=(0.0, 0.0, -1.5),
                       velocity=(0.0, 0.0, -0.4))
    assert fence.apply(ceiling, landing=True).setpoint.velocity == (0.0, 0.0, 0.0)


def test_the_acceleration_feed_forward_is_limited(fence):
    result = fence.apply(Setpoint(MODE_POSITION_VELOCITY, position=(0, 0, -1),
                                  acceleration=(6.0, 8.0, 0.0)))
    assert math.hypot(*result.setpoint.acceleration) == pytest.approx(5.0)
    assert result.clamped == ('acceleration',)


def test_changes_below_the_report_tolerance_are_applied_but_not_reported(fence):
    result = fence.apply(Setpoint(MODE_POSITION, position=(0.0, 0.0, 0.004)))
    assert result.setpoint.position[2] == 0.0 and result.clamped == ()


def test_the_fence_refuses_a_setpoint_not_in_the_world_frame(fence):
    with pytest.raises(ValueError, match='FRAME_WORLD'):
        fence.apply(Setpoint(MODE_VELOCITY, FRAME_HEADING))


def test_custom_limits_are_used():
    fence = Geofence(GeofenceParams(x_max=0.5, y_max=3.0, altitude_min=0.2, altitude_max=3.0,
                                    v_xy_max=1.0, v_z_max=0.5))
    result = fence.apply(Setpoint(MODE_POSITION_VELOCITY, position=(1.0, 2.5, 0.0),
                                  velocity=(0.0, 2.0, 1.0)))
    assert result.setpoint.position == pytest.approx((0.5, 2.5, -0.2))
    assert result.setpoint.velocity == pytest.approx((0.0, 1.0, 0.0))


@pytest.mark.parametrize('fields, name', [({'x_max': 0.0}, 'x_max'),
                                          ({'v_z_max': -1.0}, 'v_z_max'),
                                          ({'edge_decel': math.nan}, 'edge_decel'),
                                          ({'altitude_min': 2.0}, 'altitude')])
def test_bad_limits_are_refused_naming_them(fields, name):
    with pytest.raises(ValueError, match=name):
        GeofenceParams(**fields)
