"""The estimator on a vehicle it was not tuned for: start anywhere, observability, learning.

Pure core tests (no ROS) on exact synthetic readings; the simulated foreign-vehicle
set is scored in tests/batch/test_foreign_vehicle.py and by ``vaa bench foreign``.
"""

import math
from pathlib import Path

import numpy as np
import pytest

from vaa_common import so3
from vaa_estimator.av_estimator import AvEstimator, VelocityInput
from vaa_estimator.drag import DragEstimator
from vaa_estimator.mag_online import OnlineMagCalibration
from vaa_estimator.params import (
    GPS_PROFILE,
    GRAVITY,
    EstimatorParams,
    gps_parameter_yaml,
    ros_parameter_yaml,
)

DT = 0.005
FIELD = (22.6e-6, 5.0e-6, -52.6e-6)


def tilt_deg(q1, q2) -> float:
    """Angle between the body z axes of two attitudes [deg]."""
    z1 = so3.third_column(so3.from_quaternion(q1))
    z2 = so3.third_column(so3.from_quaternion(q2))
    cos = sum(a * b for a, b in zip(z1, z2, strict=True))
    return math.degrees(math.acos(max(-1.0, min(1.0, cos))))


def test_the_shipped_parameter_file_is_the_one_generated_from_the_defaults():
    shipped = Path(__file__).resolve().parents[1] / 'config' / 'av_estimator.yaml'
    assert shipped.read_text(encoding='utf-8') == ros_parameter_yaml(), (
        'regenerate it: python -m vaa_estimator.params > config/av_estimator.yaml')


def test_the_shipped_gnss_overlay_is_the_one_generated_from_the_gps_profile():
    shipped = Path(__file__).resolve().parents[1] / 'config' / 'av_estimator_gps.yaml'
    assert shipped.read_text(encoding='utf-8') == gps_parameter_yaml(), (
        'regenerate it: python -m vaa_estimator.params --gps > config/av_estimator_gps.yaml')
    EstimatorParams(**GPS_PROFILE).validate()      # every overlay value is in its range


def test_in_steady_flight_it_starts_at_once_on_the_first_mocap_attitude_and_velocity():
    q = so3.to_quaternion(so3.from_yaw_and_down(0.7, (0.17, -0.1, 0.98)))
    r = so3.from_quaternion(q)
    v = (1.5, -0.5, 0.0)
    est = AvEstimator()
    est.velocity(VelocityInput(0.0, v, q, (0.0, 0.0, -1.5), 0.0))
    out = est.imu(0.005, (0.0, 0.0, 0.0), so3.mul_t_vec(r, (0.0, 0.0, -GRAVITY)))
    assert out.initialized                            # no still window, no 3 s timeout
    assert tilt_deg(out.q_ned_frd, q) < 1e-6
    np.testing.assert_allclose(out.velocity_world_ned, v)
    np.testing.assert_allclose(out.accel_bias, 0.0)   # not taken from a moving window


def test_a_still_imu_in_steady_motion_is_not_a_still_window():
    est = AvEstimator()
    q = (1.0, 0.0, 0.0, 0.0)
    for k in range(300):     # 1.5 s of IMU-still samples while the mocap says 0.5 m/s
        t = k * DT
        if k % 5 == 0:
            est.velocity(VelocityInput(t, (0.5, 0.0, 0.0), q, (0.5 * t, 0.0, -1.0), t))
        out = est.imu(t, (0.0, 0.0, 0.0), (0.03, 0.0, -GRAVITY))
    assert out.initialized and est.fine_alignments == 0
    # a still window would have taken all 0.03 m/s^2 at once; in flight it is learned slowly
    assert 0.0 < out.accel_bias[0] < 0.01


def _hover(est, seconds, bias, t0=0.0, mocap_attitude=True):
    """A steady hover at a 5 deg tilt with an accelerometer bias; mocap at 40 Hz."""
    q = so3.to_quaternion(so3.exp_rotation((math.radians(5.0), 0.0, 0.0)))
    r = so3.from_quaternion(q)
    f = so3.mul_t_vec(r, (0.0, 0.0, -GRAVITY))
    out = None
    for k in range(int(round(seconds / DT))):
        t = t0 + k * DT
        est.mag(t, so3.mul_t_vec(r, FIELD))
        if k % 5 == 0:
            est.velocity(VelocityInput(t, (0.0, 0.0, 0.0), q if mocap_attitude else None,
                                       (0.0, 0.0, -1.5), t))
        out = est.imu(t, (0.0, 0.0, 0.0), tuple(f[i] + bias[i] for i in range(3)))
    return out, q


def test_with_the_mocap_attitude_a_hovering_vehicle_learns_its_accelerometer_bias():
    bias = (0.1, -0.1, 0.0)
    out, q = _hover(AvEstimator(), 30.0, bias)
    assert out.accel_bias_observable
    np.testing.assert_allclose(out.accel_bias[:2], bias[:2], atol=0.01)
    assert tilt_deg(out.q_ned_frd, q) < 0.05


def test_without_the_mocap_attitude_a_hover_holds_the_bias_and_says_it_is_unobservable():
    bias = (0.1, -0.1, 0.0)
    out, q = _hover(AvEstimator(), 30.0, bias, mocap_attitude=False)
    assert not out.accel_bias_observable
    np.testing.assert_allclose(out.accel_bias, 0.0)              # held, not guessed
    # the attitude-only result: the tilt takes the bias, |b_xy| / g = 0.83 deg
    assert tilt_deg(out.q_ned_frd, q) == pytest.approx(
        math.degrees(math.hypot(*bias[:2]) / GRAVITY), abs=0.15)


def _drag_flight(seconds, c, wind, speed_amplitude, seed=0, gust=0.0):
    """Samples (dt, a_frd, v_ned, R) of a level flight at speed_amplitude sin(0.9 t) in x."""
    rng = np.random.default_rng(seed)
    r = so3.IDENTITY
    g = np.zeros(2)
    for k in range(int(seconds / DT)):
        t = k * DT
        g = g * math.exp(-DT / 4.0) + gust * math.sqrt(1 - math.exp(-2 * DT / 4.0)) * \
            rng.normal(size=2)
        v = (speed_amplitude * math.sin(0.9 * t), 0.5 * speed_amplitude * math.cos(0.45 * t),
             0.0)
        v_air = (v[0] - wind[0] - g[0], v[1] - wind[1] - g[1])
        a = (-c * GRAVITY * v_air[0] + rng.normal(0, 0.05),
             -c * GRAVITY * v_air[1] + rng.normal(0, 0.05), -GRAVITY)
        yield DT, a, v, r


def test_c_is_learned_in_a_3_m_s_wind_and_trusted_once_more_certain_than_the_guess():
    est = DragEstimator(EstimatorParams())        # configured c 0.05 +- 0.025
    for sample in _drag_flight(30.0, 0.1, (2.4, 1.8), 2.0):
        est.update(*sample)
    assert est.c == pytest.approx(0.1, rel=0.02)
    assert est.std < 0.01 and est.trusted == pytest.approx(0.1, rel=0.02)
    assert est.value == est.trusted and est.known


def test_in_a_hover_c_stays_the_configured_one_and_is_not_known():
    est = DragEstimator(EstimatorParams())
    for sample in _drag_flight(30.0, 0.1, (2.4, 1.8), 0.02, gust=0.6):
        est.update(*sample)
    assert est.trusted is None and est.value == 0.05
    assert not est.known                          # only c W is observable in a hover


def test_the_drag_standard_deviation_covers_the_error_in_gusts():
    errors, stds = [], []
    for seed in range(6):
        est = DragEstimator(EstimatorParams())
        for sample in _drag_flight(30.0, 0.1, (2.4, 1.8), 2.0, seed=seed, gust=0.6):
            est.update(*sample)
        errors.append(abs(est.c - 0.1))
        stds.append(est.std)
    # a standard deviation: about two thirds of the errors within one, all within three
    assert sum(e < s for e, s in zip(errors, stds, strict=True)) >= 3
    assert all(e < 3.0 * s for e, s in zip(errors, stds, strict=True))


def test_the_online_magnetometer_calibration_separates_an_offset_from_the_field():
    cal = OnlineMagCalibration()
    offset = (3e-6, -2e-6, 4e-6)
    rng = np.random.default_rng(1)
    for k in range(3000):                       # 30 s at 100 Hz, tilting +-15 deg
        t = k * 0.01
        rot = so3.exp_rotation((0.26 * math.sin(0.7 * t), 0.26 * math.sin(1.1 * t + 1.0),
                                0.3 * math.sin(0.2 * t)))
        m = so3.mul_t_vec(rot, FIELD)
        m = tuple(m[i] + offset[i] + rng.normal(0, 0.2e-6) for i in range(3))
        cal.update(t, 0.01, m, rot)
    assert cal.ready
    np.testing.assert_allclose(cal.offset_frd, offset, atol=0.5e-6)
    np.testing.assert_allclose(cal.field_ned, FIELD, atol=0.5e-6)
