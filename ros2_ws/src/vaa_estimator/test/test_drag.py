"""The drag-model inversion (eq. 4) and the online fit of c."""

import math

import pytest
import transforms3d.euler as te

from vaa_common import so3
from vaa_estimator.drag import DragEstimator, body_velocity_from_drag
from vaa_estimator.params import EstimatorParams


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
