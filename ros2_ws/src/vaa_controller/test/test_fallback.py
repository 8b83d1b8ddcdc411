"""The attitude-only landing flown on raw IMU samples when the estimator is stale."""

import math

import numpy as np
import pytest

from vaa_controller.fallback import AttitudeOnlyLanding
from vaa_controller.velocity_controller import GRAVITY

M = 1.5


def descend(landing, height, steps=4000, dt=0.005, accel_bias_error=0.0):
    """A point mass under the fallback's thrust, upright; the ground stops it."""
    z, v_z, trace = -height, 0.0, []
    for _ in range(steps):
        _, thrust = landing.command(dt)
        a_z = GRAVITY - thrust / M
        if z >= 0.0 and (v_z > 0.0 or a_z >= 0.0):
            a_z = -v_z / dt                      # the ground stops it (an impact) or holds it
        accel_frd = (0.0, 0.0, a_z - GRAVITY + accel_bias_error)   # what the IMU measures
        landing.propagate(dt, (0.0, 0.0, 0.0), accel_frd)
        v_z += a_z * dt
        z = min(0.0, z + v_z * dt)
        trace.append((z, v_z, thrust))
    return np.array(trace)


def test_it_descends_at_the_land_speed_and_then_lowers_the_thrust_on_the_ground():
    landing = AttitudeOnlyLanding(M, 0.5, 0.5, 41.0)
    landing.seed((1.0, 0.0, 0.0, 0.0), (0.0, 0.0, 0.0), (0, 0, 0), (0, 0, 0))
    trace = descend(landing, 1.5)
    mid = trace[int(2.0 / 0.005)]
    assert mid[1] == pytest.approx(0.5, abs=0.05)                   # 0.5 m/s down at 2 s
    assert trace[-1][0] == 0.0                                     # on the ground
    assert landing.landed(M * GRAVITY)                             # touchdown rule fires
    airborne = trace[:, 0] < -0.01
    assert np.all(trace[airborne, 2] > 0.7 * M * GRAVITY)         # never while in the air


@pytest.mark.parametrize('bias_error', [0.05, -0.05])
def test_an_accelerometer_bias_error_still_lands_without_diving(bias_error):
    landing = AttitudeOnlyLanding(M, 0.5, 0.5, 41.0)
    landing.seed((1.0, 0.0, 0.0, 0.0), (0.0, 0.0, 0.0), (0, 0, 0), (0, 0, 0))
    trace = descend(landing, 1.5, steps=6000, accel_bias_error=bias_error)
    assert np.max(trace[:, 1]) < 1.5                               # never dives
    assert trace[-1][0] == 0.0 and landing.landed(M * GRAVITY)


def test_gyro_integration_turns_the_attitude_and_keeps_the_heading_in_the_level_setpoint():
    landing = AttitudeOnlyLanding(M, 0.5, 0.5, 41.0)
    landing.seed((1.0, 0.0, 0.0, 0.0), (0.0, 0.0, 0.0), (0.0, 0.0, 0.1), (0, 0, 0))
    for _ in range(200):                          # 1 s at 0.1 + 0.5 rad/s measured yaw rate
        landing.propagate(0.005, (0.0, 0.0, 0.6), (0.0, 0.0, -GRAVITY))
    q_d, _ = landing.command(0.005)
    yaw = 2.0 * math.atan2(q_d[3], q_d[0])
    assert yaw == pytest.approx(0.5, abs=1e-6)                      # bias removed
    assert q_d[1] == 0.0 and q_d[2] == 0.0 and q_d[0] >= 0.0


def test_invalid_parameters_are_refused():
    with pytest.raises(ValueError):
        AttitudeOnlyLanding(M, 0.0, 0.5, 41.0)


def test_the_touchdown_impact_cuts_the_thrust_at_once():
    landing = AttitudeOnlyLanding(M, 0.5, 0.5, 41.0)
    landing.seed((1.0, 0.0, 0.0, 0.0), (0.0, 0.0, 0.0), (0, 0, 0), (0, 0, 0))
    landing.command(0.005)
    landing.propagate(0.005, (0, 0, 0), (0.0, 0.0, -GRAVITY))
    assert not landing.touched_down
    landing.propagate(0.005, (0, 0, 0), (0.0, 0.0, -GRAVITY - 100.0))   # 0.5 m/s stopped
    assert landing.touched_down and landing.landed(M * GRAVITY)
    assert landing.command(0.005)[1] == 0.5


def roll_deg(q) -> float:
    w, x, y, z = q
    return math.degrees(math.atan2(2.0 * (w * x + y * z), 1.0 - 2.0 * (x * x + y * y)))


def test_a_late_estimate_is_brought_up_to_date_with_the_imu_samples_stamped_after_it():
    landing = AttitudeOnlyLanding(M, 0.5, 0.5, 41.0)
    for k in range(1, 61):                        # 0.3 s rolling at 0.5 rad/s, no seed yet
        landing.propagate(0.005, (0.5, 0.0, 0.0), (0.0, 0.0, -GRAVITY), t=0.005 * k)
    landing.seed((1.0, 0.0, 0.0, 0.0), (0.0, 0.0, 0.0), (0, 0, 0), (0, 0, 0), t=0.0)
    assert roll_deg(landing.q) == pytest.approx(math.degrees(0.5 * 0.3), abs=1e-6)


def test_samples_up_to_the_estimate_stamp_are_not_applied_twice():
    landing = AttitudeOnlyLanding(M, 0.5, 0.5, 41.0)
    level = (1.0, 0.0, 0.0, 0.0)
    landing.seed(level, (0.0, 0.0, 0.0), (0, 0, 0), (0, 0, 0), t=0.0)
    for k in range(1, 61):
        landing.propagate(0.005, (0.5, 0.0, 0.0), (0.0, 0.0, -GRAVITY), t=0.005 * k)
        if k % 3 == 0:                            # an estimate 2 samples late: 0.5 rad/s * t
            t_est = 0.005 * (k - 2)
            angle = 0.5 * t_est
            landing.seed((math.cos(angle / 2), math.sin(angle / 2), 0.0, 0.0),
                         (0.0, 0.0, 0.0), (0, 0, 0), (0, 0, 0), t=t_est)
    assert roll_deg(landing.q) == pytest.approx(math.degrees(0.5 * 0.3), abs=1e-6)


def _rolling_samples(n):
    """IMU samples of a vehicle that rolls, pitches and sinks (varied, so order matters)."""
    return [(0.005, (0.5 + 0.01 * k, -0.2, 0.1 * math.sin(k / 7)),
             (0.3, -0.1, -GRAVITY + 0.2 * math.cos(k / 5))) for k in range(n)]


def test_the_state_read_after_queued_samples_equals_the_state_read_after_each_sample():
    lazy, eager = AttitudeOnlyLanding(M, 0.5, 0.5, 41.0), AttitudeOnlyLanding(M, 0.5, 0.5, 41.0)
    for landing in (lazy, eager):
        landing.seed((1.0, 0.0, 0.0, 0.0), (0.0, 0.0, 0.1), (0.01, 0, 0), (0, 0.02, 0))
    for dt, gyro, accel in _rolling_samples(150):   # more than MAX_QUEUED: a bound flush too
        lazy.propagate(dt, gyro, accel)
        eager.propagate(dt, gyro, accel)
        _ = eager.q                                 # read every sample: integrated at once
    np.testing.assert_allclose(lazy.q, eager.q, atol=1e-12)
    assert lazy.v_z == pytest.approx(eager.v_z, abs=1e-12)
    np.testing.assert_allclose(lazy.omega, eager.omega, atol=1e-12)
    (q_lazy, thrust_lazy), (q_eager, thrust_eager) = lazy.command(0.005), eager.command(0.005)
    np.testing.assert_allclose(q_lazy, q_eager, atol=1e-12)
    assert thrust_lazy == pytest.approx(thrust_eager, abs=1e-9)


def test_queued_samples_stay_bounded_while_no_one_reads_the_state():
    from vaa_controller.fallback import MAX_QUEUED
    landing = AttitudeOnlyLanding(M, 0.5, 0.5, 41.0)
    landing.seed((1.0, 0.0, 0.0, 0.0), (0.0, 0.0, 0.0), (0, 0, 0), (0, 0, 0))
    for dt, gyro, accel in _rolling_samples(10 * MAX_QUEUED):
        landing.propagate(dt, gyro, accel)
        assert len(landing._queued) < MAX_QUEUED


def test_an_estimate_supersedes_the_queued_samples_before_it():
    landing = AttitudeOnlyLanding(M, 0.5, 0.5, 41.0)
    landing.seed((1.0, 0.0, 0.0, 0.0), (0.0, 0.0, 0.0), (0, 0, 0), (0, 0, 0), t=0.0)
    for k, (dt, gyro, accel) in enumerate(_rolling_samples(20), start=1):
        landing.propagate(dt, gyro, accel, t=0.005 * k)
    landing.seed((1.0, 0.0, 0.0, 0.0), (0.0, 0.0, 0.0), (0, 0, 0), (0, 0, 0), t=0.1)
    np.testing.assert_allclose(landing.q, (1.0, 0.0, 0.0, 0.0), atol=1e-12)
    assert landing.v_z == 0.0
