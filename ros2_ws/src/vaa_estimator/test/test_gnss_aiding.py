"""GNSS aiding: the receiver, the declination, held measurements, heading from velocity."""

import math

import pytest

from vaa_common import so3
from vaa_estimator.av_estimator import AvEstimator, VelocityInput
from vaa_estimator.declination import DeclinationError, decimal_year, declination_rad
from vaa_estimator.gps_velocity import GpsFix, GpsVelocity, GpsVelocityParams
from vaa_estimator.params import GPS_PROFILE, GRAVITY, EstimatorParams

DT = 0.005
FIELD = (22.6e-6, 5.0e-6, -52.6e-6)     # NED field of the default declination (12.5 deg)


# ------------------------------------------------------------------ the receiver core
def test_a_gnss_velocity_is_dated_back_by_the_receiver_latency():
    gps = GpsVelocity(GpsVelocityParams(delay_s=0.11))
    res = gps.update(10.0, (1.0, 2.0, -0.5), 0.1)
    assert res.accepted and res.measurement.t == pytest.approx(9.89)
    assert res.measurement.velocity_ned == (1.0, 2.0, -0.5)
    assert res.measurement.q_ned_frd is None          # no attitude from a GNSS receiver


@pytest.mark.parametrize(('v', 'accuracy', 'reason'), [
    ((math.nan, 0.0, 0.0), 0.1, 'not finite'),
    ((60.0, 0.0, 0.0), 0.1, 'speed'),
    ((1.0, 0.0, 0.0), 3.0, 'speed accuracy'),
])
def test_implausible_gnss_samples_are_refused_and_counted(v, accuracy, reason):
    gps = GpsVelocity()
    res = gps.update(1.0, v, accuracy)
    assert not res.accepted and res.reason.startswith(reason) and gps.rejected == 1


def test_a_velocity_without_a_fix_is_refused():
    gps = GpsVelocity()
    gps.add_fix(GpsFix(1.0, 47.0, 8.0, 400.0, valid=False))
    assert gps.update(1.05, (0.0, 0.0, 0.0)).reason == 'no fix'


def test_a_multipath_jump_is_refused_until_the_third_sample_in_a_row_confirms_it():
    gps = GpsVelocity()
    assert gps.update(1.0, (0.0, 0.0, 0.0)).accepted
    assert not gps.update(1.2, (20.0, 0.0, 0.0)).accepted      # 100 m/s^2 implied
    assert not gps.update(1.4, (20.0, 0.0, 0.0)).accepted      # 50 m/s^2
    assert gps.update(1.6, (20.0, 0.0, 0.0)).accepted          # the third: the motion is real


def test_the_fix_becomes_a_local_ned_position_from_the_first_fix():
    gps = GpsVelocity()
    gps.add_fix(GpsFix(0.0, 48.0, 11.0, 500.0, valid=True))
    gps.add_fix(GpsFix(1.0, 48.0 + 1e-4, 11.0 + 1e-4, 498.0, valid=True))
    res = gps.update(1.0, (0.0, 0.0, 0.0))
    north, east, down = res.measurement.position_ned
    assert north == pytest.approx(11.13, abs=0.02)             # 1e-4 deg of latitude
    assert east == pytest.approx(11.13 * math.cos(math.radians(48.0)), abs=0.02)
    assert down == pytest.approx(2.0)
    later = gps.update(1.2, (1.0, 0.0, 0.0))         # 0.2 s after the fix, 1 m/s north
    assert later.measurement.position_ned[0] == pytest.approx(north + 0.2, abs=1e-9)
    assert later.measurement.t_pose == later.measurement.t


# ------------------------------------------------------------------ declination
@pytest.mark.parametrize(('lat', 'lon', 'year', 'expected_deg'), [
    (-35.3, 149.1, 2015.0, 12.3),     # Canberra: the project's old default, 12.5
    (47.4, 8.5, 2023.5, 3.2),         # Zurich
    (47.6, -122.3, 2020.0, 15.3),     # Seattle
    (40.7, -74.0, 2020.0, -12.9),     # New York: west is negative
])
def test_the_declination_is_the_world_magnetic_models_east_positive(lat, lon, year,
                                                                     expected_deg):
    assert math.degrees(declination_rad(lat, lon, 0.0, year)) == pytest.approx(
        expected_deg, abs=1.0)


def test_a_position_off_the_globe_is_refused_and_a_unix_time_becomes_a_decimal_year():
    with pytest.raises(DeclinationError):
        declination_rad(95.0, 0.0, 0.0, 2020.0)
    assert decimal_year(1_688_169_600.0) == pytest.approx(2023.5, abs=0.01)   # 2023-07-01


# ------------------------------------------------------------------ the estimator
def _still_start(est: AvEstimator, seconds: float = 1.0) -> float:
    t = 0.0
    for _ in range(int(seconds / DT)):
        est.mag(t, FIELD)
        est.imu(t, (0.0, 0.0, 0.0), (0.0, 0.0, -GRAVITY))
        t += DT
    assert est.initialized
    return t


def test_a_held_gnss_velocity_is_fused_once_not_once_per_imu_step():
    # A 0.5 m/s step held for 0.5 s (one period of a 2 Hz receiver, the slowest logged):
    # the estimate moves to about the measurement (0.60 m/s: the tilt it took to explain
    # a step the IMU did not feel carries it a little past). Re-applying the same
    # innovation at every step of k2_v = 6 1/s carries v2 to 1.76 m/s.
    est = AvEstimator(EstimatorParams(**GPS_PROFILE))
    t = _still_start(est)
    est.velocity(VelocityInput(t, (0.0, 0.0, 0.0)))       # aided at rest (not a restart)
    for _ in range(20):
        est.imu(t, (0.0, 0.0, 0.0), (0.0, 0.0, -GRAVITY))
        t += DT
    est.velocity(VelocityInput(t, (0.5, 0.0, 0.0)))
    for _ in range(int(0.5 / DT)):
        est.mag(t, FIELD)
        out = est.imu(t, (0.0, 0.0, 0.0), (0.0, 0.0, -GRAVITY))
        t += DT
    assert out.inertial_aiding
    assert 0.4 < out.velocity_world_ned[0] < 0.7


def _attitude(f_ned):
    """Yaw-0 attitude whose thrust axis (body -z) is along the specific force ``f``."""
    n = math.sqrt(sum(x * x for x in f_ned))
    z = (-f_ned[0] / n, -f_ned[1] / n, -f_ned[2] / n)          # body z (down) in NED
    x = (1.0 - z[0] * z[0], -z[0] * z[1], -z[0] * z[2])        # e1 less its z part
    nx = math.sqrt(sum(c * c for c in x))
    x = (x[0] / nx, x[1] / nx, x[2] / nx)
    y = so3.cross(z, x)
    return (x[0], y[0], z[0], x[1], y[1], z[1], x[2], y[2], z[2])


def test_a_gnss_velocity_of_poor_reported_accuracy_moves_the_estimate_less():
    gps = GpsVelocity()
    assert gps.update(1.0, (0.0, 0.0, 0.0), 0.2).measurement.weight == 1.0
    assert gps.update(1.2, (0.0, 0.0, 0.0), 0.9).measurement.weight == pytest.approx(1 / 9)
    moved = []
    for weight in (1.0, 1.0 / 9.0):
        est = AvEstimator(EstimatorParams(**GPS_PROFILE))
        t = _still_start(est)
        est.velocity(VelocityInput(t, (0.0, 0.0, 0.0)))          # aided, at rest
        for _ in range(20):
            est.imu(t, (0.0, 0.0, 0.0), (0.0, 0.0, -GRAVITY))
            t += DT
        est.velocity(VelocityInput(t, (0.5, 0.0, 0.0), weight=weight))
        for _ in range(int(0.5 / DT)):
            out = est.imu(t, (0.0, 0.0, 0.0), (0.0, 0.0, -GRAVITY))
            t += DT
        moved.append(out.velocity_world_ned[0])
    assert moved[1] == pytest.approx(moved[0] / 9.0, rel=0.2)


def test_a_live_gnss_measurement_weighs_by_its_velocity_std_as_the_replay_does():
    from vaa_estimator.conversions import velocity_input
    from vaa_msgs.msg import VelocityMeasurement

    msg = VelocityMeasurement()
    msg.source, msg.world_valid, msg.velocity_std = VelocityMeasurement.SOURCE_GPS, True, 0.6
    assert velocity_input(msg).weight == pytest.approx(0.25)
    msg.velocity_std = 0.08
    assert velocity_input(msg).weight == 1.0
    msg.source, msg.velocity_std = VelocityMeasurement.SOURCE_MOCAP, 0.6
    assert velocity_input(msg).weight == 1.0


def _circle_flight(est: AvEstimator, t0: float, seconds: float, heading_error_deg: float,
                   gnss_rate: float = 5.0, mag_rate: float = 0.0, jitter_s: float = 0.0,
                   rng=None, yawing: bool = False) -> tuple[float, float]:
    """A vehicle at yaw 0 flying a 6 m circle at 4 m/s: (final heading, tilt RMS of the last 10 s).

    The IMU is made from the kinematics (the specific force R^T (a - g e3), the body rate
    from R(t)); the estimate starts with the heading off by ``heading_error_deg``. With
    ``mag_rate`` > 0 a magnetometer reads ``R^T FIELD`` that often; with ``jitter_s``
    the IMU intervals are ``DT`` +- up to that much (``rng``), as in PX4 logs. ``yawing``:
    the nose follows the velocity (0.67 rad/s of yaw) instead of pointing north.
    """
    radius, speed = 6.0, 4.0
    w = speed / radius

    def state(t):
        c, s = math.cos(w * t), math.sin(w * t)
        v = (-speed * s, speed * c, 0.0)
        f = (-speed * w * c, -speed * w * s, -GRAVITY)         # a - g e3, NED
        if not yawing:
            return v, f, _attitude(f)
        turn = so3.exp_rotation((0.0, 0.0, w * t + math.pi / 2))    # nose along v
        return v, f, so3.matmul(turn, _attitude(so3.mul_t_vec(turn, f)))

    v, f, r = state(0.0)
    est.reset_attitude(so3.to_quaternion(so3.matmul(
        so3.exp_rotation((0.0, 0.0, math.radians(heading_error_deg))), r)))
    t, next_gps, next_mag, r_prev, tilts = 0.0, 0.0, 0.0, r, []
    while t < seconds:
        dt = DT + (rng.uniform(-jitter_s, jitter_s) if jitter_s else 0.0)
        t += dt
        v, f, r = state(t)
        d = so3.matmul(tuple(r_prev[i] for i in (0, 3, 6, 1, 4, 7, 2, 5, 8)), r)  # R^T R'
        omega = ((d[7] - d[5]) / (2 * dt), (d[2] - d[6]) / (2 * dt), (d[3] - d[1]) / (2 * dt))
        r_prev = r
        if t >= next_gps:
            est.velocity(VelocityInput(t0 + t, v))
            next_gps += 1.0 / gnss_rate
        if mag_rate and t >= next_mag:
            est.mag(t0 + t, so3.mul_t_vec(r, FIELD))
            next_mag += 1.0 / mag_rate
        out = est.imu(t0 + t, omega, so3.mul_t_vec(r, f))
        if t > seconds - 10.0:
            z_est = so3.third_row(so3.from_quaternion(out.q_ned_frd))
            z_true = so3.third_row(r)
            dot = sum(a * b for a, b in zip(z_est, z_true, strict=True))
            tilts.append(math.degrees(math.acos(max(-1.0, min(1.0, dot)))))
    err = so3.yaw_of(so3.from_quaternion(out.q_ned_frd)) - so3.yaw_of(r)
    heading = abs(math.degrees((err + math.pi) % (2 * math.pi) - math.pi))
    return heading, math.sqrt(sum(x * x for x in tilts) / len(tilts))


def test_gnss_velocity_corrects_a_heading_error_while_the_vehicle_accelerates():
    params = {**GPS_PROFILE, 'k_mag': 0.0}
    with_yaw = AvEstimator(EstimatorParams(**params))
    without = AvEstimator(EstimatorParams(**{**params, 'k2_r_yaw': 0.0}))
    errors = [_circle_flight(est, _still_start(est), 30.0, 30.0)[0]
              for est in (with_yaw, without)]
    assert errors[0] < 3.0
    assert errors[1] > 15.0      # the paper's tilt-only D2r cannot see the heading


def test_jittered_imu_intervals_and_a_2_hz_magnetometer_keep_the_attitude_within_a_degree():
    import random

    est = AvEstimator(EstimatorParams(**{**GPS_PROFILE, 'mag_field_ned': FIELD}))
    heading, tilt = _circle_flight(est, _still_start(est), 40.0, 10.0, mag_rate=2.0,
                                   jitter_s=0.001, rng=random.Random(4),   # 4-6 ms, 2 Hz
                                   yawing=True)
    assert heading < 1.0 and tilt < 0.5
