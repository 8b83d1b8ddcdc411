"""The flight controller's setpoint handling: modes, frames, limits, yaw modes."""

import math

import numpy as np
import pytest
import transforms3d.euler as te

from vaa_controller.flight_controller import (
    FRAME_BODY,
    FRAME_HEADING,
    MODE_POSITION,
    MODE_POSITION_VELOCITY,
    MODE_VELOCITY,
    YAW_ANGLE,
    YAW_RATE,
    FlightController,
    Setpoint,
)

FACING_EAST = tuple(te.euler2quat(0.0, 0.0, math.pi / 2, 'sxyz'))


def test_a_heading_frame_velocity_is_rotated_by_the_vehicle_yaw():
    ctl = FlightController()
    v, _ = ctl.desired_velocity_ned(Setpoint(MODE_VELOCITY, FRAME_HEADING,
                                             velocity=(1.0, 0.0, 0.0)), FACING_EAST, (0, 0, 0))
    np.testing.assert_allclose(v, (0.0, 1.0, 0.0), atol=1e-12)     # forward = east


def test_a_body_frame_velocity_uses_the_full_attitude():
    ctl = FlightController()
    v, _ = ctl.desired_velocity_ned(Setpoint(MODE_VELOCITY, FRAME_BODY,
                                             velocity=(0.0, 1.0, 0.0)), FACING_EAST, (0, 0, 0))
    np.testing.assert_allclose(v, (-1.0, 0.0, 0.0), atol=1e-12)    # right of east = south


def test_position_mode_flies_toward_the_target_with_limited_speed():
    ctl = FlightController()
    v, _ = ctl.desired_velocity_ned(Setpoint(MODE_POSITION, position=(10.0, 0.0, -1.0)),
                                    (1, 0, 0, 0), (0.0, 0.0, -1.0))
    assert v[0] == pytest.approx(ctl.p.v_max_xy) and v[1] == 0.0 and v[2] == 0.0
    v, _ = ctl.desired_velocity_ned(Setpoint(MODE_POSITION_VELOCITY, position=(0.1, 0.0, -1.0),
                                             velocity=(0.5, 0.0, 0.0)),
                                    (1, 0, 0, 0), (0.0, 0.0, -1.0))
    assert v[0] == pytest.approx(0.5 + 1.5 * 0.1)                  # feed-forward + P


def test_yaw_rate_mode_integrates_and_yaw_angle_mode_tracks():
    ctl = FlightController()
    level = (1.0, 0.0, 0.0, 0.0)
    for _ in range(200):                          # 1 s at 0.5 rad/s
        out = ctl.update(0.005, Setpoint(MODE_VELOCITY, yaw_mode=YAW_RATE, yaw_rate=0.5),
                         level, (0, 0, 0), (0, 0, 0), (0, 0, 0), (0, 0, -1))
    yaw_d = math.atan2(2 * out.q_d[0] * out.q_d[3], 1 - 2 * out.q_d[3] ** 2)
    assert yaw_d == pytest.approx(0.5, abs=1e-6)
    out = ctl.update(0.005, Setpoint(MODE_VELOCITY, yaw_mode=YAW_ANGLE, yaw=-1.0), level,
                     (0, 0, 0), (0, 0, 0), (0, 0, 0), (0, 0, -1))
    assert math.atan2(2 * out.q_d[0] * out.q_d[3], 1 - 2 * out.q_d[3] ** 2) == pytest.approx(
        -1.0)


def test_hover_gives_four_equal_motor_thrusts_summing_to_the_weight():
    out = FlightController().update(0.005, Setpoint(MODE_VELOCITY), (1, 0, 0, 0), (0, 0, 0),
                                    (0, 0, 0), (0, 0, 0), (0, 0, -1))
    np.testing.assert_allclose(out.motor_thrust, 1.5 * 9.80665 / 4, rtol=1e-9)
