"""av_estimator: innovation signs, start-up, robustness, and accuracy on the simulator."""

import dataclasses
import math

import numpy as np
import pytest
import transforms3d.euler as te
import transforms3d.quaternions as tq

from vaa_common import so3
from vaa_estimator.av_estimator import (
    STATUS_ALIGNING,
    STATUS_DEGRADED,
    STATUS_OK,
    AvEstimator,
    VelocityInput,
)
from vaa_estimator.params import GRAVITY, EstimatorParameterError, EstimatorParams

DT = 0.005
LEVEL_F = (0.0, 0.0, -GRAVITY)          # specific force of a still, level vehicle (FRD)
FIELD = (22.6e-6, 5.0e-6, -52.6e-6)     # NED field of the default declination (12.5 deg)


def still(est, seconds, t0=0.0, q=None, mag=True, mocap=True):
    """Feed a still vehicle with attitude q (default level, north) for some seconds."""
    q = (1.0, 0.0, 0.0, 0.0) if q is None else q
    r = so3.from_quaternion(q)
    f = so3.mul_t_vec(r, (0.0, 0.0, -GRAVITY))
    m = so3.mul_t_vec(r, FIELD)
    out = None
    for k in range(int(round(seconds / DT))):
        t = t0 + k * DT
        if mag:
            est.mag(t, m)
        if mocap and k % 5 == 0:
            est.velocity(VelocityInput(t, (0.0, 0.0, 0.0), q, (0.0, 0.0, -1.0), t))
        out = est.imu(t, (0.0, 0.0, 0.0), f)
    return out


def angle_deg(q1, q2):
    d = tq.qmult(tq.qinverse(np.array(q1)), np.array(q2))
    return math.degrees(2.0 * math.acos(min(1.0, abs(d[0]))))


def test_aligns_only_after_the_still_window_then_reports_aiding():
    est = AvEstimator()
    out = still(est, 0.3)
    assert out.status == STATUS_ALIGNING and not out.initialized
    out = still(est, 1.0, t0=0.3)
    assert out.initialized and out.status == STATUS_OK and out.inertial_aiding


def test_start_up_takes_yaw_from_the_magnetometer_and_declination_without_mocap():
    q_east = te.euler2quat(0.0, 0.0, math.radians(90.0), 'sxyz')
    est = AvEstimator()
    out = still(est, 1.0, q=tuple(q_east), mocap=False)
    assert out.initialized and out.status == STATUS_DEGRADED
    assert angle_deg(out.q_ned_frd, q_east) < 0.5


def test_start_up_averages_the_gyro_bias_and_with_mocap_the_accelerometer_bias():
    est = AvEstimator()
    q = (1.0, 0.0, 0.0, 0.0)
    for k in range(200):
        t = k * DT
        est.velocity(VelocityInput(t, (0.0, 0.0, 0.0), q, (0.0, 0.0, 0.0), t))
        est.mag(t, FIELD)
        out = est.imu(t, (0.01, -0.02, 0.005), (0.03, -0.04, -GRAVITY + 0.02))
    np.testing.assert_allclose(out.gyro_bias, (0.01, -0.02, 0.005), atol=1e-9)
    np.testing.assert_allclose(out.accel_bias, (0.03, -0.04, 0.02), atol=1e-9)
    assert angle_deg(out.q_ned_frd, q) < 1e-6


def test_a_tilt_error_is_reduced_by_the_velocity_innovation():
    est = AvEstimator()
    still(est, 1.0)
    tilted = so3.to_quaternion(so3.exp_rotation((math.radians(3.0), 0.0, 0.0)))
    est.reset_attitude(tilted)
    before = angle_deg(est.imu(1.0, (0, 0, 0), LEVEL_F).q_ned_frd, (1, 0, 0, 0))
    out = still(est, 5.0, t0=1.0 + DT)
    after = angle_deg(out.q_ned_frd, (1, 0, 0, 0))
    assert before == pytest.approx(3.0, abs=0.05)
    assert after < 0.5 * before


def test_without_aiding_the_drag_innovation_alone_levels_the_attitude():
    est = AvEstimator()
    still(est, 1.0, mocap=False)
    est.reset_attitude(so3.to_quaternion(so3.exp_rotation((0.0, math.radians(3.0), 0.0))))
    out = still(est, 10.0, t0=1.0, mocap=False)
    assert out.status == STATUS_DEGRADED
    assert angle_deg(out.q_ned_frd, (1, 0, 0, 0)) < 1.5    # from 3 deg; slow pole ~0.12 1/s


def test_the_magnetometer_corrects_yaw_and_leaves_roll_and_pitch_alone():
    est = AvEstimator()
    still(est, 1.0, mocap=False)
    r_err = so3.from_quaternion(te.euler2quat(0.0, 0.0, math.radians(10.0), 'sxyz'))
    est.reset_attitude(so3.to_quaternion(r_err))
    out = still(est, 10.0, t0=1.0, mocap=False)
    roll, pitch, yaw = te.quat2euler(out.q_ned_frd, 'sxyz')
    assert abs(math.degrees(yaw)) < 5.0                 # from 10 deg, gain 0.1 1/s
    assert abs(roll) < 1e-9 and abs(pitch) < 1e-9      # exactly untouched by the yaw term


def test_the_mocap_yaw_alignment_pulls_the_heading_to_the_mocap_attitude():
    est = AvEstimator()
    still(est, 1.0)
    est.reset_attitude(tuple(te.euler2quat(0.0, 0.0, math.radians(-30.0), 'sxyz')))
    out = still(est, 4.0, t0=1.0)
    assert angle_deg(out.q_ned_frd, (1, 0, 0, 0)) < 1.0


ACCEL_BIAS = (0.08, -0.06, 0.0)         # [m/s^2] FRD: 0.5 deg of tilt if taken for gravity


def mag_start_then_mocap(currents, still_after=0.0):
    """Align on a magnetometer with an uncalibrated hard iron, then mocap arrives (still).

    The IMU has an accelerometer bias, which a start without mocap cannot tell
    from tilt. Returns the estimator, the heading error before and just after
    the first mocap sample, and the last output after ``still_after`` more seconds.
    """
    est = AvEstimator()
    hard_iron = (2.0e-6, -1.5e-6, 0.0)                  # [T] FRD, not known to the estimator
    m = tuple(FIELD[i] + hard_iron[i] for i in range(3))
    f = tuple(LEVEL_F[i] + ACCEL_BIAS[i] for i in range(3))
    level = (1.0, 0.0, 0.0, 0.0)
    for k in range(200):                                  # 1 s, no mocap yet
        t = k * DT
        est.esc(t, currents)
        est.mag(t, m)
        out = est.imu(t, (0.0, 0.0, 0.0), f)
    assert out.initialized and out.status == STATUS_DEGRADED
    before = abs(math.degrees(te.quat2euler(out.q_ned_frd, 'sxyz')[2]))     # heading error
    out = None
    for k in range(200, 201 + int(round(still_after / DT))):
        t = k * DT
        est.esc(t, currents)
        est.mag(t, m)
        if k % 5 == 0:
            est.velocity(VelocityInput(t, (0.0, 0.0, 0.0), level, (0.0, 0.0, 0.0), t))
        out = est.imu(t, (0.0, 0.0, 0.0), f)
        if k == 200:
            after = abs(math.degrees(te.quat2euler(out.q_ned_frd, 'sxyz')[2]))
    return est, before, after, out


def test_the_first_mocap_attitude_on_the_ground_realigns_a_magnetometer_heading_at_once():
    est, before, after, _ = mag_start_then_mocap(currents=(0.0, 0.0, 0.0, 0.0))   # motors off
    assert before > 2.0                                  # the hard iron's heading error
    assert after < 0.05
    assert est.yaw_realignments == 1
    assert math.degrees(abs(est.last_yaw_realignment)) == pytest.approx(before, abs=0.05)


def test_half_a_second_still_after_that_aligns_on_the_mocap_attitude_and_learns_the_biases():
    est, _, _, out = mag_start_then_mocap(currents=(0.0, 0.0, 0.0, 0.0), still_after=0.6)
    assert est.fine_alignments == 1
    assert angle_deg(out.q_ned_frd, (1.0, 0.0, 0.0, 0.0)) < 0.02
    np.testing.assert_allclose(out.accel_bias, ACCEL_BIAS, atol=0.005)


def test_in_flight_the_first_mocap_attitude_is_converged_to_not_jumped_to():
    est, before, after, _ = mag_start_then_mocap(currents=(6.0, 6.0, 6.0, 6.0), still_after=0.6)
    assert est.yaw_realignments == 0 and est.fine_alignments == 0
    assert after == pytest.approx(before, abs=0.1)


def test_nan_inf_and_out_of_range_samples_are_counted_and_never_propagated():
    est = AvEstimator()
    still(est, 1.0)
    before = est.imu(1.0, (0, 0, 0), LEVEL_F)
    for bad in ((math.nan, 0, 0), (math.inf, 0, 0), (0, 0, 1e6)):
        out = est.imu(1.01, bad, LEVEL_F)
        assert out.q_ned_frd == before.q_ned_frd
    out = est.imu(1.02, (0, 0, 0), (0, math.nan, -9.8))
    assert out.rejected_imu == 4
    assert est.imu(0.99, (0, 0, 0), LEVEL_F).rejected_imu == 5     # time going backwards
    assert not est.velocity(VelocityInput(1.0, (math.nan, 0.0, 0.0)))
    assert not est.mag(1.0, (math.inf, 0.0, 0.0))
    out = still(est, 1.0, t0=1.1)
    assert all(math.isfinite(v) for v in (*out.q_ned_frd, *out.velocity_world_ned))


def test_aiding_lost_after_the_timeout_and_regained_with_a_counted_reset():
    est = AvEstimator()
    out = still(est, 2.0)
    assert out.inertial_aiding
    out = still(est, 1.0, t0=2.0, mocap=False)
    assert not out.inertial_aiding and out.status == STATUS_DEGRADED
    assert out.aiding_age > 0.2
    out = still(est, 1.0, t0=3.0)
    assert out.inertial_aiding and out.aiding_resets == 1


def burst(params):
    est = AvEstimator(params)
    still(est, 1.0)
    for k in range(20):                              # a wild velocity burst of 20 m/s, 0.1 s
        t = 1.0 + k * DT
        if k % 5 == 0:
            est.velocity(VelocityInput(t, (20.0, 0.0, 0.0), (1, 0, 0, 0), (0, 0, -1), t))
        out = est.imu(t, (0, 0, 0), LEVEL_F)
    return out


def test_a_large_velocity_innovation_is_saturated_not_followed():
    saturated = burst(EstimatorParams())
    unsaturated = burst(EstimatorParams(velocity_gate=100.0))
    gate_bound = EstimatorParams().k2_v * EstimatorParams().velocity_gate * 0.1
    # the innovation term moves v2 by k2_v * gate * 0.1 s = 0.9 m/s at most; the attitude
    # turning in response (D2r) adds a few percent through R2 a
    assert saturated.velocity_world_ned[0] <= 1.1 * gate_bound
    assert unsaturated.velocity_world_ned[0] > 4.0 * saturated.velocity_world_ned[0]
    assert saturated.rejected_velocity == 1


def test_invalid_parameters_are_refused_with_their_name():
    with pytest.raises(EstimatorParameterError, match='k1_v'):
        EstimatorParams(k1_v=-1.0).validate()
    with pytest.raises(EstimatorParameterError, match='mag_current_coefficients'):
        EstimatorParams(mag_current_coefficients=(0.0,) * 3).validate()
    assert dataclasses.replace(EstimatorParams(), k_w=2.0).validate().k_w == 2.0


def test_motor_current_compensation_removes_the_esc_field_from_the_magnetometer():
    coupling = (0.3e-6, 0.1e-6, -0.2e-6, 0.15e-6, -0.1e-6, 0.25e-6, 0.1e-6, -0.2e-6,
                0.4e-6, 0.3e-6, 0.35e-6, 0.3e-6)           # T/A, 3 x 4 (the simulator's)
    currents = (8.0, 0.0, 0.0, 8.0)          # field mostly across the heading: turns it
    disturbed = tuple(FIELD[r] + sum(coupling[4 * r + j] * currents[j] for j in range(4))
                      for r in range(3))

    def yaw_after(params):
        est = AvEstimator(params)
        still(est, 1.0, mocap=False)            # aligned on the clean field, motors off
        for k in range(2000):                   # 10 s with two motors drawing 8 A each
            t = 1.0 + k * DT
            est.esc(t, currents)
            est.mag(t, disturbed)
            out = est.imu(t, (0, 0, 0), LEVEL_F)
        return abs(math.degrees(te.quat2euler(out.q_ned_frd, 'sxyz')[2]))

    compensated = yaw_after(EstimatorParams(mag_current_coefficients=coupling))
    raw = yaw_after(EstimatorParams())
    assert compensated < 0.1
    assert raw > 2.0                                       # the interference turns the heading


def test_a_gyro_bias_appearing_after_start_up_is_learned_with_the_right_sign():
    est = AvEstimator()
    still(est, 1.0)
    bias = (0.004, -0.003, 0.002)
    for k in range(int(60.0 / DT)):        # 60 s still, aided, with a new gyro bias
        t = 1.0 + k * DT
        est.mag(t, FIELD)
        if k % 5 == 0:
            est.velocity(VelocityInput(t, (0.0, 0.0, 0.0), (1, 0, 0, 0), (0, 0, -1), t))
        out = est.imu(t, bias, LEVEL_F)
    np.testing.assert_allclose(out.gyro_bias_inertial, bias, atol=0.001)
    np.testing.assert_allclose(out.gyro_bias, bias, atol=0.001)     # Filter 1 takes it over
    assert angle_deg(out.q_ned_frd, (1, 0, 0, 0)) < 0.2


def test_the_coupling_pulls_filter_1_onto_filter_2_while_aided():
    est = AvEstimator()
    still(est, 1.0)
    est.r1 = so3.exp_rotation((math.radians(2.0), 0.0, 0.0))       # Filter 1 alone is off
    out = est.imu(1.0, (0, 0, 0), LEVEL_F)
    assert math.degrees(out.filter_disagreement) == pytest.approx(2.0, abs=0.05)   # 1 step in
    out = still(est, 2.0, t0=1.0 + DT)
    assert math.degrees(out.filter_disagreement) < 0.05                  # k1_rc = 2 1/s
    assert angle_deg(out.q_ned_frd, (1, 0, 0, 0)) < 0.05
