"""The trajectory generator's pieces are smooth, consistent and stay where they should."""

from __future__ import annotations

import math

import numpy as np
import pytest

from ground_station_fsm.geofence import GeofenceParams
from ground_station_fsm.trajectories import (
    MODE_POSITION_VELOCITY,
    MODE_VELOCITY,
    YAW_ANGLE,
    Brake,
    Chain,
    Descend,
    Hold,
    Line,
    PhaseCurve,
    Planner,
    Profile,
    TrajectoryParams,
    Turn,
    VelocitySteps,
    Waypoint,
    WaypointError,
    circle_shape,
    figure_eight_shape,
    fit_start,
    parse_waypoints,
    rotate_body,
    rotate_z,
    wrap_angle,
)
from vaa_common.rotations import yaw_of_quaternion

BOX = GeofenceParams().box
DT = 0.01


def samples(piece, duration=None, dt=DT):
    """Samples every ``dt`` up to, and exactly at, the end."""
    end = piece.duration if duration is None else duration
    times = [k * dt for k in range(int(end / dt) + 1) if k * dt < end - 1e-9] + [end]
    return [piece.sample(t) for t in times]


def assert_consistent(items, dt=DT, accel_bound=None, tol=0.02):
    """Velocity is the derivative of position, acceleration of velocity (central differences)."""
    p = np.array([s.position for s in items])
    v = np.array([s.velocity for s in items])
    a = np.array([s.acceleration for s in items])
    if len(items) < 3:
        return
    dp = (p[2:] - p[:-2]) / (2 * dt)
    dv = (v[2:] - v[:-2]) / (2 * dt)
    assert np.max(np.abs(dp - v[1:-1])) < tol
    assert np.max(np.abs(dv - a[1:-1])) < 5 * tol
    if accel_bound is not None:
        assert np.max(np.linalg.norm(a, axis=1)) <= accel_bound * 1.001 + 1e-9
        assert np.max(np.linalg.norm(np.diff(v, axis=0), axis=1)) <= accel_bound * dt * 1.01


# ---------------------------------------------------------------- pieces

@pytest.mark.parametrize('distance, speed, accel', [(2.0, 0.5, 1.0), (0.1, 1.0, 1.0),
                                                    (3.0, 0.8, 0.5), (0.0, 1.0, 1.0)])
def test_a_profile_covers_its_distance_from_rest_to_rest_within_its_limits(distance, speed,
                                                                           accel):
    profile = Profile(distance, speed, accel)
    ts = np.linspace(0, profile.duration, 400)
    values = np.array([profile.at(t) for t in ts])
    assert values[-1][0] == pytest.approx(distance, abs=1e-9)
    assert values[0][1] == 0.0 and abs(values[-1][1]) < 1e-9
    assert np.all(values[:, 1] <= speed + 1e-9) and np.all(values[:, 1] >= -1e-12)
    assert np.all(np.abs(values[:, 2]) <= accel + 1e-9)
    assert np.all(np.diff(values[:, 0]) >= -1e-12)


def test_a_long_profile_cruises_at_its_speed():
    profile = Profile(3.0, 0.5, 1.0)
    assert profile.at(profile.duration / 2)[1] == 0.5
    assert profile.duration == pytest.approx(2 * 0.75 + (3.0 - 0.5 * 0.75) / 0.5)


def test_a_profile_refuses_a_non_positive_speed():
    with pytest.raises(ValueError, match='speed'):
        Profile(1.0, 0.0, 1.0)


def test_a_brake_comes_to_rest_within_its_deceleration_and_is_smooth():
    brake = Brake((0.0, 0.0, -1.0), (1.2, -0.9, 0.3), 0.0, 1.0)
    assert brake.duration == pytest.approx(1.5 * np.linalg.norm((1.2, -0.9, 0.3)))
    items = samples(brake)
    assert np.allclose(items[0].velocity, (1.2, -0.9, 0.3))
    assert np.allclose(items[-1].velocity, 0.0, atol=1e-9)
    assert np.allclose(items[-1].position, brake.end)
    assert np.allclose(brake.end, np.array((0.0, 0.0, -1.0)) + np.array((1.2, -0.9, 0.3))
                       * brake.duration / 2)
    assert_consistent(items, accel_bound=1.0)


def test_a_brake_towards_a_face_brakes_harder_to_stop_on_it():
    brake = Brake((1.5, 0.0, -1.0), (1.0, 0.0, 0.0), 0.0, 1.0, BOX, 5.0)
    assert brake.end[0] == pytest.approx(1.7)
    assert 1.0 < brake.max_accel <= 5.0
    assert_consistent(samples(brake), accel_bound=brake.max_accel)
    inside_far = Brake((0.0, 0.0, -1.0), (1.0, 0.0, 0.0), 0.0, 1.0, BOX, 5.0)
    assert inside_far.duration == pytest.approx(1.5)
    late = Brake((1.69, 0.0, -1.0), (2.0, 0.0, 0.0), 0.0, 1.0, BOX, 5.0)
    assert late.max_accel == pytest.approx(5.0) and late.end[0] > 1.7


def test_a_brake_at_rest_takes_no_time():
    brake = Brake((1.0, 2.0, -1.0), (0.0, 0.0, 0.0), 0.3, 1.0)
    assert brake.duration == 0.0
    assert np.allclose(brake.sample(0.0).position, (1.0, 2.0, -1.0))


def test_a_line_goes_from_a_to_b_at_its_speed():
    line = Line((0, 0, -1), (1.5, 1.0, -1.2), 0.2, 0.5, 1.0)
    items = samples(line)
    assert np.allclose(items[0].position, (0, 0, -1)) and np.allclose(items[-1].position,
                                                                      (1.5, 1.0, -1.2))
    assert max(np.linalg.norm(s.velocity) for s in items) == pytest.approx(0.5)
    assert all(s.yaw == 0.2 and s.mode == MODE_POSITION_VELOCITY for s in items)
    assert_consistent(items, accel_bound=1.0)


def test_a_turn_takes_the_short_way_round():
    turn = Turn((0, 0, -1), 3.0, -3.0, 0.5, 0.5)
    yaws = [s.yaw for s in samples(turn)]
    assert turn.profile.distance == pytest.approx(2 * math.pi - 6.0)
    assert wrap_angle(yaws[-1] + 3.0) == pytest.approx(0.0, abs=1e-9)
    assert turn.duration > 0
    assert all(abs(wrap_angle(b - a)) < 0.01 for a, b in zip(yaws, yaws[1:], strict=False))


def test_descend_goes_down_at_the_land_speed_then_stops_at_the_floor_and_pushes():
    piece = Descend((0.3, 0.2, -1.0), 0.0, 0.4, 1.0, 0.0)
    mid = piece.sample(1.5)
    assert mid.velocity[2] == pytest.approx(0.4) and mid.position[2] < 0.0
    late = piece.sample(10.0)
    assert late.position[2] == 0.0 and late.velocity[2] == pytest.approx(0.4)
    assert np.allclose(late.position[:2], (0.3, 0.2))
    assert math.isinf(piece.duration)
    assert_consistent(samples(piece, 2.5))


def test_the_figure_eight_starts_and_ends_at_rest_at_its_centre_after_one_period():
    shape = figure_eight_shape(1.2, 0.6)
    curve = PhaseCurve((0.1, -0.2, -1.0), shape, 0.0, 10.0, 1, 2.0, math.hypot(1.2, 1.2),
                       math.hypot(1.2, 2.4))
    assert curve.duration == pytest.approx(12.0)
    items = samples(curve)
    for s in (items[0], items[-1]):
        assert np.allclose(s.position, (0.1, -0.2, -1.0), atol=1e-9)
        assert np.allclose(s.velocity, 0.0, atol=1e-9)
    xy = np.array([s.position[:2] for s in items])
    assert xy[:, 0].max() == pytest.approx(1.3, abs=1e-3)
    assert xy[:, 1].min() == pytest.approx(-0.8, abs=1e-3)
    assert_consistent(items, accel_bound=curve.max_accel)
    assert curve.max_accel < 2.0


def test_the_circle_keeps_its_radius_about_a_centre_south_of_the_start():
    curve = PhaseCurve((0.5, 0.0, -1.0), circle_shape(0.8), 0.0, 8.0, 1, 2.0, 0.8, 0.8)
    items = samples(curve)
    centre = np.array((0.5 - 0.8, 0.0))
    radii = [np.linalg.norm(s.position[:2] - centre) for s in items]
    assert np.allclose(radii, 0.8, atol=1e-9)
    assert items[len(items) // 4].position[1] > 0     # leaves towards the east
    assert_consistent(items, accel_bound=curve.max_accel)


def test_a_curve_refuses_a_ramp_longer_than_its_cycles():
    with pytest.raises(ValueError, match='ramp'):
        PhaseCurve((0, 0, -1), circle_shape(1.0), 0.0, 2.0, 1, 3.0, 1.0, 1.0)


def test_velocity_steps_are_velocity_mode_ramps_that_return_to_rest():
    steps = VelocitySteps((0, 0, -1), (1, 0, 0), 0.0, [(0.5, 2.0), (0.0, 1.0), (-0.5, 2.0)],
                          1.0)
    items = samples(steps)
    assert all(s.mode == MODE_VELOCITY for s in items)
    assert max(s.velocity[0] for s in items) == pytest.approx(0.5)
    assert min(s.velocity[0] for s in items) == pytest.approx(-0.5)
    assert abs(items[-1].velocity[0]) < 1e-9
    assert steps.extent[0] == pytest.approx(0.0, abs=1e-9)
    assert steps.extent[1] == pytest.approx(0.5 * (0.75 + 2.0), abs=1e-3)
    assert_consistent(items, accel_bound=1.0)


def test_a_chain_runs_its_pieces_in_turn_and_says_when_it_is_done():
    chain = Chain([Line((0, 0, -1), (1, 0, -1), 0.0, 0.5, 1.0), Hold((1, 0, -1), 0.0, 2.0)])
    assert not chain.sample(chain.duration - 0.01).done
    end = chain.sample(chain.duration + 0.5)
    assert end.done and np.allclose(end.position, (1, 0, -1))
    infinite = Chain([Hold((0, 0, -1), 0.0)])
    assert not infinite.sample(1e6).done


def test_a_sample_becomes_a_world_frame_yaw_angle_setpoint():
    sp = Hold((1, 2, -1), 0.4).sample(0.0).setpoint()
    assert sp.frame == 0 and sp.yaw_mode == YAW_ANGLE and sp.yaw == 0.4
    assert sp.mode == MODE_POSITION_VELOCITY and sp.position == (1.0, 2.0, -1.0)


# -------------------------------------------------------------- planner

@pytest.fixture
def planner():
    return Planner(TrajectoryParams(), BOX)


def inside(position, margin=0.0):
    return all(lo + margin - 1e-9 <= position[i] <= hi - margin + 1e-9
               for i, (lo, hi) in enumerate(BOX))


PATTERNS = ['figure_eight', 'circle', 'rectangle', 'shuttle_x', 'shuttle_y', 'steps_x',
            'steps_y', 'compass']


def build(planner, name, p0, v0):
    if name.startswith('shuttle'):
        return planner.shuttle(p0, v0, 0.0, 0 if name.endswith('x') else 1)
    if name.startswith('steps'):
        return planner.velocity_steps(p0, v0, 0.0, 0 if name.endswith('x') else 1)
    return getattr(planner, name)(p0, v0, 0.0)


@pytest.mark.parametrize('name', PATTERNS)
@pytest.mark.parametrize('start', [(0.0, 0.0, -1.0), (1.6, -1.6, -1.0), (-1.5, 1.2, -0.4)])
def test_every_pattern_starts_at_the_current_state_is_smooth_and_fits_the_fence(planner, name,
                                                                                start):
    v0 = (0.4, -0.3, 0.1)
    plan = build(planner, name, start, v0)
    items = samples(plan.chain)
    assert np.allclose(items[0].position, start) and np.allclose(items[0].velocity, v0)
    assert items[-1].done and np.allclose(items[-1].velocity, 0.0, atol=1e-9)
    positions = [s for s in items if s.mode != MODE_VELOCITY]
    assert_consistent(positions, accel_bound=plan.chain.max_accel)
    assert plan.fits
    assert all(inside(s.position) for s in items if s.mode != MODE_VELOCITY)
    if name.startswith('steps'):
        assert any(s.mode == MODE_VELOCITY for s in items)


def test_a_pattern_is_moved_only_as_far_as_needed_to_fit(planner):
    plan = planner.figure_eight((0.0, 0.0, -1.0), (0.0, 0.0, 0.0), 0.0)
    assert plan.moved == 0.0
    plan = planner.figure_eight((1.0, 0.0, -1.0), (0.0, 0.0, 0.0), 0.0)
    assert plan.moved == pytest.approx(1.0 - (1.7 - 0.1 - 1.2))


def test_fit_start_keeps_the_pattern_inside_or_centres_it_when_it_cannot_fit():
    start, fits = fit_start((1.5, 0.0, -1.0), (-1.0, -0.5, 0.0), (1.0, 0.5, 0.0), BOX, 0.1)
    assert fits and start[0] == pytest.approx(0.6) and start[1] == 0.0
    start, fits = fit_start((1.5, 0.0, -1.0), (-3.0, 0.0, 0.0), (3.0, 0.0, 0.0), BOX, 0.1)
    assert not fits and start[0] == 0.0


def test_hover_brakes_and_holds_where_it_stops(planner):
    plan = planner.hover((0.0, 0.0, -1.0), (1.0, 0.0, 0.0), 0.0)
    end = plan.chain.sample(100.0)
    assert not end.done and end.position[0] == pytest.approx(0.75)


def test_take_off_is_a_vertical_climb_to_the_hover_height(planner):
    plan = planner.takeoff((0.3, -0.4, 0.0), (0, 0, 0), 0.0)
    items = samples(plan.chain)
    assert np.allclose(items[-1].position, (0.3, -0.4, -1.0))
    assert all(np.allclose(s.position[:2], (0.3, -0.4)) for s in items)
    assert max(-s.velocity[2] for s in items) == pytest.approx(0.5)


def test_compass_flies_north_east_south_west_then_the_origin_at_hover_height(planner):
    plan = planner.compass((0.0, 0.0, -1.0), (0, 0, 0), 0.0)
    items = samples(plan.chain, dt=0.05)
    held = []
    for s in items:
        if np.linalg.norm(s.velocity) < 1e-9:
            point = tuple(np.round(s.position, 6))
            if not held or held[-1] != point:
                held.append(point)
    assert held == [(0.0, 0.0, -1.0), (1.0, 0.0, -1.0), (0.0, 1.0, -1.0), (-1.0, 0.0, -1.0),
                    (0.0, -1.0, -1.0), (0.0, 0.0, -1.0)]


def test_waypoints_are_clamped_into_the_fence_and_turn_to_their_heading(planner):
    points = [Waypoint((3.0, 0.0, -1.0), yaw=math.pi / 2, dwell=0.5),
              Waypoint((0.0, 0.5, -0.5), speed=0.3)]
    plan = planner.waypoints((0.0, 0.0, -1.0), (0, 0, 0), 0.0, points)
    items = samples(plan.chain)
    assert max(s.position[0] for s in items) == pytest.approx(1.7)
    assert items[-1].yaw == pytest.approx(math.pi / 2)
    assert np.allclose(items[-1].position, (0.0, 0.5, -0.5))
    assert_consistent(items, accel_bound=1.0)


def test_land_brakes_then_descends_at_the_current_xy(planner):
    plan = planner.land((0.5, 0.5, -1.0), (0.3, 0.0, 0.0), 0.0)
    late = plan.chain.sample(30.0)
    assert late.position[2] == 0.0 and late.velocity[2] == pytest.approx(0.4)
    assert late.position[0] == pytest.approx(0.5 + 0.3 * 1.5 * 0.3 / 2)


# ------------------------------------------------------------- waypoints

def test_a_waypoint_file_is_parsed_with_defaults_and_per_point_fields():
    points, speed, dwell = parse_waypoints(
        'speed: 0.4\ndwell: 2.0\nwaypoints:\n  - [1.0, 0.0, -1.0]\n'
        '  - {x: 0.0, y: 1.0, z: -1.2, yaw_deg: 90, dwell: 0.5, speed: 0.2}\n')
    assert speed == 0.4 and dwell == 2.0
    assert points[0] == Waypoint((1.0, 0.0, -1.0))
    assert points[1].yaw == pytest.approx(math.pi / 2) and points[1].dwell == 0.5
    assert points[1].speed == 0.2


@pytest.mark.parametrize('text, words', [
    ('waypoints: [', 'YAML'),
    ('- [1, 2, 3]', 'mapping'),
    ('waypoints: []', 'non-empty'),
    ('waypoints:\n  - [1, 2]', 'waypoint 0'),
    ('waypoints:\n  - [1, 2, 3]\n  - {x: 1, y: 2}', 'waypoint 1: missing z'),
    ('waypoints:\n  - {x: 1, y: 2, z: .nan}', 'not finite'),
    ('waypoints:\n  - {x: 1, y: 2, z: -1, height: 3}', 'unknown key'),
    ('waypoints:\n  - [1, 2, "a"]', 'expected a number'),
    ('speed: -1\nwaypoints:\n  - [1, 2, 3]', 'speed must be positive'),
    ('rate: 1\nwaypoints:\n  - [1, 2, 3]', 'unknown key'),
])
def test_a_bad_waypoint_file_is_an_error_naming_the_entry(text, words):
    with pytest.raises(WaypointError, match=words):
        parse_waypoints(text)


# -------------------------------------------------------------- geometry

def test_rotations_and_yaw_follow_ned_conventions():
    assert np.allclose(rotate_z(math.pi / 2, (1.0, 0.0, 0.0)), (0.0, 1.0, 0.0))
    half = math.sqrt(0.5)
    q_east = (half, 0.0, 0.0, half)                      # nose east
    assert yaw_of_quaternion(q_east) == pytest.approx(math.pi / 2)
    assert np.allclose(rotate_body(q_east, (1.0, 0.0, 0.0)), (0.0, 1.0, 0.0))
    assert wrap_angle(3 * math.pi) == pytest.approx(-math.pi)


def test_trajectory_parameters_refuse_non_positive_values_naming_them():
    with pytest.raises(ValueError, match='figure8_period'):
        TrajectoryParams(figure8_period=0.0)
    with pytest.raises(ValueError, match='curve_ramp'):
        TrajectoryParams(curve_ramp=9.0)
    assert TrajectoryParams(dwell=0.0).dwell == 0.0
