"""vaa_common.so3, the float rotation math of the estimator, is exact (against transforms3d)."""

import math

import numpy as np
import pytest
import transforms3d.euler as te
import transforms3d.quaternions as tq

from vaa_common import so3


def test_rotation_helpers_agree_with_transforms3d():
    rng = np.random.default_rng(0)
    for _ in range(50):
        q = rng.normal(size=4)
        q /= np.linalg.norm(q)
        r = so3.from_quaternion(q)
        np.testing.assert_allclose(np.reshape(r, (3, 3)), tq.quat2mat(q), atol=1e-12)
        np.testing.assert_allclose(tq.quat2mat(so3.to_quaternion(r)), tq.quat2mat(q),
                                   atol=1e-12)
        assert so3.to_quaternion(r)[0] >= 0.0
        w = rng.normal(size=3) * 0.3
        angle = np.linalg.norm(w)
        np.testing.assert_allclose(np.reshape(so3.exp_rotation(tuple(w)), (3, 3)),
                                   tq.quat2mat(tq.axangle2quat(w / angle, angle)), atol=1e-12)


def test_the_attitude_built_from_gravity_and_yaw_reproduces_both():
    r = so3.from_quaternion(te.euler2quat(0.7, 0.2, -0.3, 'rzyx'))   # yaw, pitch, roll
    r2 = so3.from_yaw_and_down(so3.yaw_of(r), so3.third_row(r))
    np.testing.assert_allclose(r2, r, atol=1e-12)


def test_pa_of_two_rotations_is_the_small_rotation_between_them():
    base = so3.from_quaternion(te.euler2quat(0.4, -0.1, 0.2, 'rzyx'))
    delta = so3.exp_rotation((0.01, -0.02, 0.005))        # world-frame rotation
    rotated = so3.matmul(delta, base)
    np.testing.assert_allclose(so3.vee_pa_product_t(rotated, base), (0.01, -0.02, 0.005),
                               atol=1e-5)           # sin(angle) ~ angle to second order
    angle = math.sqrt(0.01**2 + 0.02**2 + 0.005**2)
    q_rotated, q_base = so3.to_quaternion(rotated), so3.to_quaternion(base)
    assert so3.quaternion_angle(q_rotated, q_base) == pytest.approx(angle, rel=1e-6)
    assert so3.quaternion_angle(q_rotated, tuple(-c for c in q_base)) == pytest.approx(
        angle, rel=1e-6)                                   # q and -q are the same attitude


def test_a_step_is_bit_for_bit_the_product_with_the_exponential_map():
    rng = np.random.default_rng(7)
    r = so3.exp_rotation(tuple(rng.normal(size=3)))
    for scale in (1e-4, 1e-2, 0.3, 2.0):          # both branches of Rodrigues' formula
        for _ in range(50):
            omega, dt = tuple(float(v) for v in rng.normal(scale=scale, size=3)), 0.005
            expected = so3.matmul(r, so3.exp_rotation((omega[0] * dt, omega[1] * dt,
                                                       omega[2] * dt)))
            assert so3.step(r, omega, dt) == expected
            r = so3.step(r, omega, 50.0 * dt)
    assert so3.step(so3.IDENTITY, (0.0, 0.0, 0.0), 0.005) == so3.IDENTITY
