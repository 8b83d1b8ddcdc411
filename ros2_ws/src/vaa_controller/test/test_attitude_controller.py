"""The quaternion attitude controller turns the short way and converges on a rigid body."""

import math

import numpy as np
import pytest
import transforms3d.quaternions as tq

from vaa_controller.attitude_controller import (
    AttitudeController,
    AttitudeControlParams,
    quaternion_error,
    rotation_angle,
)

LEVEL = np.array([1.0, 0.0, 0.0, 0.0])


def test_a_small_roll_error_gives_a_restoring_roll_torque():
    q_d = tq.axangle2quat([1, 0, 0], math.radians(5.0))      # desired: 5 deg right wing down
    torque, rate = AttitudeController().update(0.005, LEVEL, (0, 0, 0), q_d)
    assert rate[0] > 0.0 and torque[0] > 0.0
    assert abs(torque[1]) < 1e-12 and abs(torque[2]) < 1e-12


def test_the_error_takes_the_short_way_round():
    q_d = tq.axangle2quat([0, 0, 1], math.radians(190.0))    # = -170 deg
    e = quaternion_error(LEVEL, q_d)
    assert e[0] >= 0.0 and e[3] < 0.0                        # turn -170, not +190


def test_the_gyroscopic_term_cancels_omega_cross_j_omega():
    ctl = AttitudeController(AttitudeControlParams(k_rate=(1e-9, 1e-9, 1e-9),
                                                   k_i_yaw_rate=0.0))
    omega = np.array([1.0, -2.0, 0.5])
    torque, _ = ctl.update(0.005, LEVEL, omega, LEVEL)
    j = np.array(ctl.p.inertia)
    np.testing.assert_allclose(torque, np.cross(omega, j * omega), atol=1e-6)


def test_a_rigid_body_converges_from_a_40_degree_error_within_2_s():
    ctl = AttitudeController()
    j = np.array(ctl.p.inertia)
    q = tq.axangle2quat([1, 1, 0], math.radians(40.0))
    q_d = tq.axangle2quat([0, 0, 1], math.radians(30.0))
    w = np.zeros(3)
    dt = 0.001
    for _ in range(2000):
        torque, _ = ctl.update(dt, q, w, q_d)
        w = w + dt * (torque - np.cross(w, j * w)) / j
        angle = np.linalg.norm(w) * dt
        if angle > 0:
            q = tq.qmult(q, tq.axangle2quat(w / np.linalg.norm(w), angle))
    assert math.degrees(rotation_angle(q, q_d)) < 0.5


def test_the_yaw_rate_integral_is_bounded():
    ctl = AttitudeController()
    for _ in range(10000):
        ctl.update(0.005, LEVEL, (0.0, 0.0, -5.0), LEVEL, (0.0, 0.0, 2.0))
    assert abs(ctl.yaw_integral) <= ctl.p.yaw_integral_max


def test_invalid_gains_are_refused():
    with pytest.raises(ValueError):
        AttitudeControlParams(k_q=0.0)
