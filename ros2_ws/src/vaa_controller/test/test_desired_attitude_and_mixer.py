"""Remark 1's desired attitude and the X mixer's saturation priorities."""

import math

import numpy as np
import pytest
import transforms3d.quaternions as tq

from vaa_controller.desired_attitude import desired_quaternion, desired_rotation
from vaa_controller.mixer import (
    SATURATION_MOTOR,
    SATURATION_THRUST,
    SATURATION_TILT,
    SATURATION_YAW,
    Mixer,
)

HOVER = 1.5 * 9.80665


@pytest.mark.parametrize('yaw', [0.0, 0.5, -2.0, math.pi])
def test_level_thrust_gives_a_pure_yaw_rotation_with_non_negative_q0(yaw):
    q = desired_quaternion((0.0, 0.0, 1.0), yaw)
    assert q[0] >= 0.0
    expected = tq.axangle2quat([0, 0, 1], yaw)
    assert abs(abs(float(np.dot(q, expected))) - 1.0) < 1e-12


def test_a_tilted_thrust_keeps_the_body_z_axis_and_the_heading():
    gamma = np.array([0.3, -0.2, 0.9])
    gamma /= np.linalg.norm(gamma)
    yaw = 0.8
    chi, nu, g = desired_rotation(tuple(gamma), yaw)
    r = np.column_stack([chi, nu, g])
    np.testing.assert_allclose(r.T @ r, np.eye(3), atol=1e-12)
    assert np.linalg.det(r) == pytest.approx(1.0)
    np.testing.assert_allclose(r[:, 2], gamma, atol=1e-12)
    eta = np.array([math.cos(yaw), math.sin(yaw), 0.0])
    projected = eta - (eta @ gamma) * gamma              # eta on the plane normal to gamma
    np.testing.assert_allclose(chi, projected / np.linalg.norm(projected), atol=1e-12)
    assert float(np.dot(nu, eta)) == pytest.approx(0.0, abs=1e-12)
    np.testing.assert_allclose(tq.quat2mat(desired_quaternion(tuple(gamma), yaw)), r,
                               atol=1e-12)


def test_thrust_parallel_to_the_heading_stays_defined_and_continuous():
    eta = (1.0, 0.0, 0.0)                       # thrust axis along the heading: degenerate
    near = desired_rotation((1.0, 0.0, 0.002), 0.0)
    at = desired_rotation(eta, 0.0, previous_right=near[1])
    np.testing.assert_allclose(at[1], near[1], atol=0.01)
    for axis in at:
        assert all(math.isfinite(c) for c in axis)


def test_hover_thrust_is_shared_equally_and_nothing_saturates():
    f, flags = Mixer().mix(HOVER, (0.0, 0.0, 0.0))
    np.testing.assert_allclose(f, HOVER / 4)
    assert flags == 0


def test_torque_signs_match_the_motor_layout():
    m = Mixer()
    f, _ = m.mix(HOVER, (0.0, 0.0, 0.05))
    assert f[0] > f[2] and f[1] > f[3]           # +yaw: the CCW motors 0 and 1 push more
    f, _ = m.mix(HOVER, (0.2, 0.0, 0.0))
    assert f[2] > f[0] and f[1] > f[3]           # +roll (right down): the left motors 1, 2
    f, _ = m.mix(HOVER, (0.0, 0.2, 0.0))
    assert f[0] > f[1] and f[2] > f[3]           # +pitch (nose up): the front motors 0, 2
    np.testing.assert_allclose(m.a @ m.mix(HOVER, (0.1, -0.05, 0.02))[0],
                               [HOVER, 0.1, -0.05, 0.02], atol=1e-9)


def test_yaw_is_given_up_first_and_roll_pitch_and_thrust_are_kept():
    m = Mixer()
    f, flags = m.mix(30.0, (0.3, 0.0, 0.5))     # far more yaw than the motors can give
    wrench = m.a @ f
    assert flags & SATURATION_YAW and not flags & SATURATION_TILT
    assert wrench[0] == pytest.approx(30.0) and wrench[1] == pytest.approx(0.3)
    assert 0.0 <= wrench[3] < 0.5
    assert f.min() >= 0.0 and f.max() <= 10.34 + 1e-9


def test_roll_that_does_not_fit_is_scaled_and_the_thrust_shifted():
    m = Mixer()
    f, flags = m.mix(40.0, (3.0, 0.0, 0.0))     # near full thrust and a huge roll torque
    assert flags & SATURATION_THRUST and flags & SATURATION_MOTOR
    wrench = m.a @ f
    assert wrench[1] > 0.0                       # still rolls the right way
    assert f.min() >= 0.0 and f.max() <= 10.34 + 1e-9


def test_a_big_torque_at_low_thrust_never_raises_the_collective_beyond_ten_percent():
    from vaa_controller.mixer import SATURATION_TILT, Mixer
    mixer = Mixer()
    for thrust in (0.5, 2.0, 8.0):
        f, flags = mixer.mix(thrust, (3.0, -3.0, 0.5))          # far more than fits
        assert sum(f) <= 1.1 * thrust + 1e-9                    # no lift-off on the ground
        assert flags & SATURATION_TILT
        assert f.min() >= 0.0


def test_roll_pitch_that_fits_with_a_small_raise_is_kept_whole():
    import numpy as np

    from vaa_controller.mixer import Mixer
    mixer = Mixer()
    # 0.1 N per motor asked; the roll differential needs +-0.105 N: a 5 % raise
    f, _ = mixer.mix(0.4, (0.0924, 0.0, 0.0))
    torque = mixer.a @ f
    np.testing.assert_allclose(torque[1], 0.0924, rtol=1e-9)
    assert 0.4 < torque[0] <= 0.44
