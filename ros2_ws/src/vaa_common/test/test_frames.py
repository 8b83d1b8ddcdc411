"""Frame conversions NED/FRD <-> ENU/FLU agree with physics and with transforms3d."""

import math

import numpy as np
import pytest
import transforms3d.quaternions as t3q

from vaa_common.frames import (
    FrameError,
    enu_to_ned,
    flu_to_frd,
    frd_to_flu,
    ned_to_enu,
    q_enu_flu_to_q_ned_frd,
    q_ned_frd_to_q_enu_flu,
)
from vaa_common.rotations import quat_canonical, quat_multiply, quat_to_rotmat


def random_unit_quaternions(n, seed=7):
    rng = np.random.default_rng(seed)
    q = rng.normal(size=(n, 4))
    return q / np.linalg.norm(q, axis=1, keepdims=True)


def test_north_east_down_maps_to_enu_axes():
    np.testing.assert_allclose(ned_to_enu([1.0, 0.0, 0.0]), [0.0, 1.0, 0.0])
    np.testing.assert_allclose(ned_to_enu([0.0, 1.0, 0.0]), [1.0, 0.0, 0.0])
    np.testing.assert_allclose(ned_to_enu([0.0, 0.0, 1.0]), [0.0, 0.0, -1.0])


def test_body_right_and_down_map_to_flu_minus_left_and_minus_up():
    np.testing.assert_allclose(frd_to_flu([0.0, 1.0, 0.0]), [0.0, -1.0, 0.0])
    np.testing.assert_allclose(frd_to_flu([0.0, 0.0, 1.0]), [0.0, 0.0, -1.0])
    np.testing.assert_allclose(frd_to_flu([2.0, 0.0, 0.0]), [2.0, 0.0, 0.0])


def test_vector_conversions_are_their_own_inverse():
    v = np.array([0.3, -1.2, 4.5])
    np.testing.assert_allclose(enu_to_ned(ned_to_enu(v)), v)
    np.testing.assert_allclose(flu_to_frd(frd_to_flu(v)), v)


def test_level_vehicle_facing_north_has_rep103_yaw_of_plus_90_degrees():
    q_enu_flu = q_ned_frd_to_q_enu_flu([1.0, 0.0, 0.0, 0.0])
    expected = [math.cos(math.pi / 4), 0.0, 0.0, math.sin(math.pi / 4)]
    np.testing.assert_allclose(q_enu_flu, expected, atol=1e-12)


def test_level_vehicle_facing_east_is_identity_in_enu_flu():
    yaw_east_ned = [math.cos(math.pi / 4), 0.0, 0.0, math.sin(math.pi / 4)]
    np.testing.assert_allclose(q_ned_frd_to_q_enu_flu(yaw_east_ned), [1.0, 0.0, 0.0, 0.0],
                               atol=1e-12)


def test_converted_attitude_rotates_converted_vectors_consistently():
    rng = np.random.default_rng(3)
    for q_ned_frd in random_unit_quaternions(50):
        v_frd = rng.normal(size=3)
        r_ned_frd = quat_to_rotmat(q_ned_frd)
        r_enu_flu = quat_to_rotmat(q_ned_frd_to_q_enu_flu(q_ned_frd))
        np.testing.assert_allclose(r_enu_flu @ frd_to_flu(v_frd), ned_to_enu(r_ned_frd @ v_frd),
                                   atol=1e-12)


def test_attitude_round_trip_returns_the_same_rotation():
    for q in random_unit_quaternions(50, seed=11):
        back = q_enu_flu_to_q_ned_frd(q_ned_frd_to_q_enu_flu(q))
        np.testing.assert_allclose(back, quat_canonical(q), atol=1e-12)


def test_rotation_matrix_and_product_match_transforms3d():
    qs = random_unit_quaternions(20, seed=5)
    for q1, q2 in zip(qs[:10], qs[10:], strict=True):
        np.testing.assert_allclose(quat_to_rotmat(q1), t3q.quat2mat(q1), atol=1e-12)
        np.testing.assert_allclose(quat_multiply(q1, q2), t3q.qmult(q1, q2), atol=1e-12)


def test_canonical_quaternion_has_non_negative_scalar_part_and_unit_norm():
    q = quat_canonical([-2.0, 0.0, 0.0, 0.0])
    np.testing.assert_allclose(q, [1.0, 0.0, 0.0, 0.0])


@pytest.mark.parametrize('bad', [[1.0, 2.0], [0.0, 0.0, 0.0, 0.0], [math.nan, 0.0, 0.0, 1.0]])
def test_bad_quaternions_are_refused_with_a_frame_error(bad):
    with pytest.raises(FrameError):
        q_ned_frd_to_q_enu_flu(bad)


def test_a_vector_of_the_wrong_shape_is_refused():
    with pytest.raises(FrameError, match='3-vector'):
        ned_to_enu([1.0, 2.0, 3.0, 4.0])


def test_closed_form_attitude_conversion_equals_the_quaternion_product_definition():
    from vaa_common.frames import Q_ENU_NED, Q_FRD_FLU
    for q in random_unit_quaternions(100, seed=13):
        expected = quat_canonical(quat_multiply(Q_ENU_NED, quat_multiply(q, Q_FRD_FLU)))
        np.testing.assert_allclose(q_ned_frd_to_q_enu_flu(q), expected, atol=1e-12)
