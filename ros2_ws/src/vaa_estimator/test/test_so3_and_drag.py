"""The estimator's rotation helpers, the drag-model inversion (eq. 4) and the online fit of c."""

import math

import numpy as np
import pytest
import transforms3d.euler as te
import transforms3d.quaternions as tq

from vaa_estimator import so3
from vaa_estimator.drag import DragEstimator, body_velocity_from_drag
from vaa_estimator.params import EstimatorParams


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


def test_a_step_is_the_product_with_the_exponential():
    r = so3.from_quaternion(te.euler2quat(0.4, -0.1, 0.2, 'rzyx'))
    for omega in ((0.3, -1.2, 2.5), (1e-8, 0.0, -1e-8)):
        np.testing.assert_allclose(so3.step(r, omega, 0.005), so3.matmul(
            r, so3.exp_rotation(tuple(w * 0.005 for w in omega))), atol=1e-15)


def test_forward_air_speed_reads_negative_ax_and_inverts_to_the_speed():
    c, g = 0.05, 9.81
    v_forward, v_right = 2.0, -1.0
    accel = (c * -g * v_forward, c * -g * v_right, -g)         # eq. 4: a_x = c a_z V_x
    assert accel[0] < 0.0
    assert body_velocity_from_drag(accel, c, 4.0) == pytest.approx((v_forward, v_right))


def test_the_drag_inversion_is_refused_without_thrust():
    assert body_velocity_from_drag((0.1, 0.1, -1.0), 0.05, 4.0) is None     # free fall
    assert body_velocity_from_drag((0.1, 0.1, 2.0), 0.05, 4.0) is None      # upside down


def test_the_online_fit_recovers_c_and_the_wind_from_20_ms_means():
    """Noise-free rows a_xy = c a_z [R^T (v - W)]_xy while yawing and tilting, passed as the
    estimator passes them: means of 4 IMU samples with v and R of the last one."""
    c, wind = 0.08, (2.0, -1.0, 0.0)
    drag = DragEstimator(EstimatorParams(drag_coefficient=0.05))
    dt = 0.005
    mean = [0.0, 0.0, 0.0]
    for k in range(int(30.0 / dt)):
        t = k * dt
        r = so3.from_quaternion(te.euler2quat(0.5 * t, 0.1 * math.sin(t), 0.1 * math.cos(t),
                                              'rzyx'))
        v = (3.0 * math.sin(2 * math.pi * t / 6.0), 2.0 * math.cos(2 * math.pi * t / 9.0), 0.0)
        a_z = -9.81
        air_body = so3.mul_t_vec(r, tuple(vi - wi for vi, wi in zip(v, wind, strict=True)))
        for i, a in enumerate((c * a_z * air_body[0], c * a_z * air_body[1], a_z)):
            mean[i] += a / 4
        if k % 4 == 3:
            drag.update(4 * dt, tuple(mean), v, r, 4)
            mean = [0.0, 0.0, 0.0]
    assert drag.samples == int(30.0 / dt)
    assert drag.c == pytest.approx(c, rel=0.01)
    assert drag._theta[1] / drag.c == pytest.approx(wind[0], abs=0.05)
    assert drag._theta[2] / drag.c == pytest.approx(wind[1], abs=0.05)
