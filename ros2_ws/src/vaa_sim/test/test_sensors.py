"""Sensor models reproduce their parameters and the schedules hold their rates."""

import math

import numpy as np
import pytest

from vaa_sim.params import GRAVITY, ImuParams, MagParams, MocapParams, SimParams, VehicleParams
from vaa_sim.rotation import from_yaw, rotation_matrix
from vaa_sim.sensors import Imu, Magnetometer, esc_currents
from vaa_sim.simulation import Simulation


def test_imu_noise_density_and_bias_of_a_long_still_record_match_the_parameters():
    params = ImuParams(gyro_bias_random_walk=0.0, accel_bias_random_walk=0.0)
    imu = Imu(params, np.random.default_rng(4))
    n = 60000                              # 300 s at 200 Hz
    f_true = np.array([0.0, 0.0, -GRAVITY])
    samples = [imu.sample(i / params.rate, f_true, np.zeros(3)) for i in range(n)]
    gyro = np.array([s.gyro_frd for s in samples])
    accel = np.array([s.accel_frd for s in samples])
    gyro_density = gyro.std(axis=0) / math.sqrt(params.rate)
    accel_density = accel.std(axis=0) / math.sqrt(params.rate)
    np.testing.assert_allclose(gyro_density, params.gyro_noise_density, rtol=0.1)
    np.testing.assert_allclose(accel_density, params.accel_noise_density, rtol=0.1)
    np.testing.assert_allclose(gyro.mean(axis=0), imu.gyro_bias, rtol=0.1, atol=2e-5)
    np.testing.assert_allclose(accel.mean(axis=0) - f_true, imu.accel_bias, rtol=0.1, atol=2e-4)


def test_imu_bias_random_walk_grows_like_the_square_root_of_time():
    params = ImuParams(gyro_bias_random_walk=1e-3)
    drifts = []
    for seed in range(40):
        imu = Imu(params, np.random.default_rng(seed))
        b0 = imu.gyro_bias.copy()
        for i in range(2000):              # 10 s
            imu.sample(i / params.rate, np.zeros(3), np.zeros(3))
        drifts.append(imu.gyro_bias - b0)
    std = np.std(np.array(drifts))
    assert std == pytest.approx(1e-3 * math.sqrt(10.0), rel=0.2)


def test_magnetometer_reads_the_rotated_earth_field_plus_hard_iron_and_motor_currents():
    params = MagParams(noise_std=0.0)
    mag = Magnetometer(params, np.random.default_rng(0))
    r = rotation_matrix(from_yaw(math.radians(90.0)))   # facing east
    still = mag.sample(r, np.zeros(4))
    expected = r.T @ np.array(params.field_ned) + np.array(params.hard_iron_frd)
    np.testing.assert_allclose(still, expected, atol=1e-15)
    # facing east, the north component of the field appears on -y (left)
    assert still[1] < 0.0
    currents = np.array([4.0, 4.0, 4.0, 4.0])
    loaded = mag.sample(r, currents)
    np.testing.assert_allclose(loaded - still, np.array(params.current_coupling) @ currents,
                               atol=1e-15)
    assert np.linalg.norm(loaded - still) > 1e-6      # more than 1 uT of interference at hover


def test_esc_current_at_hover_is_a_few_amps_per_motor_and_zero_when_disarmed():
    v = VehicleParams()
    hover = esc_currents(v, [v.hover_thrust / 4] * 4, armed=True)
    assert np.all((hover > 2.0) & (hover < 8.0))
    assert np.all(esc_currents(v, [5.0] * 4, armed=False) == 0.0)
    more = esc_currents(v, [v.hover_thrust / 2] * 4, armed=True)
    assert np.all(more > hover * 2.0)                 # P ~ T^1.5


def test_sensor_schedules_give_exact_rates_for_rates_that_do_not_divide_the_physics_rate():
    params = SimParams(mag=MagParams(rate=75.0), mocap=MocapParams(dropout_rate=0.0))
    sim = Simulation(params, np.random.default_rng(0))
    counts = {'imu': 0, 'mag': 0, 'esc': 0, 'mocap': 0, 'rc': 0}
    for _ in range(10000):                 # 10 s
        out = sim.step([0.0] * 4, False)
        counts['imu'] += out.imu is not None
        counts['mag'] += out.mag is not None
        counts['esc'] += out.esc is not None
        counts['mocap'] += len(out.mocap)
        counts['rc'] += out.rc is not None
    assert counts['imu'] == pytest.approx(2000, abs=1)
    assert counts['mag'] == pytest.approx(750, abs=1)
    assert counts['esc'] == pytest.approx(200, abs=1)
    assert counts['mocap'] == pytest.approx(1000, abs=2)
    assert counts['rc'] == pytest.approx(500, abs=1)


def test_mocap_is_delivered_after_its_latency_with_the_capture_time_as_stamp():
    params = SimParams(mocap=MocapParams(latency=0.02, dropout_rate=0.0))
    sim = Simulation(params, np.random.default_rng(0))
    delays = []
    for _ in range(1000):
        out = sim.step([0.0] * 4, False)
        delays.extend(sim.t - m.t for m in out.mocap)
    assert delays and min(delays) == pytest.approx(0.02, abs=1.1e-3)
    assert max(delays) <= 0.021 + 1e-9


def test_random_mocap_dropouts_remove_about_the_expected_fraction():
    params = SimParams(mocap=MocapParams(dropout_rate=2.0, dropout_mean_duration=0.1))
    sim = Simulation(params, np.random.default_rng(3))
    delivered = sum(len(sim.step([0.0] * 4, False).mocap) for _ in range(60000))
    lost_fraction = 1.0 - delivered / 6000.0
    assert 0.08 < lost_fraction < 0.30            # about 2/s x 0.1 s = 17 % of the time


def test_wind_gusts_have_the_configured_standard_deviation_and_mean():
    from vaa_sim.params import WindParams
    from vaa_sim.wind import Wind
    params = WindParams(mean_ned=(3.0, -1.0, 0.0), gust_std=(1.0, 0.5, 0.2),
                        gust_time_constant=0.5)
    wind = Wind(params, np.random.default_rng(8), dt=0.01)
    values = np.array([wind.step() for _ in range(200000)])
    np.testing.assert_allclose(values.mean(axis=0), params.mean_ned, atol=0.05)
    np.testing.assert_allclose(values.std(axis=0), params.gust_std, rtol=0.1)


def test_next_step_is_quiet_exactly_when_that_step_produces_nothing():
    params = SimParams()
    sim = Simulation(params, np.random.default_rng(4))
    hover = [params.vehicle.mass * GRAVITY / 4.0] * 4
    quiet = 0
    counts = {'imu': 0, 'mag': 0, 'esc': 0, 'rc': 0}
    for _ in range(3000):                       # 3 s at 1 kHz: every sensor fires many times
        predicted = sim.next_step_is_quiet()
        out = sim.step(hover, True)
        produced = (out.imu is not None or out.mag is not None or out.esc is not None
                    or bool(out.mocap) or out.gps is not None or out.truth is not None
                    or out.rc is not None)
        assert predicted == (not produced), f'step to t = {out.t:.3f} s'
        quiet += predicted
        for name in counts:
            counts[name] += getattr(out, name) is not None
    # the quiet steps skip no sample: every sensor still comes at its rate
    rates = {'imu': params.imu.rate, 'mag': params.mag.rate, 'esc': params.mocap.esc_rate,
             'rc': params.mocap.rc_rate}
    for name, rate in rates.items():
        assert abs(counts[name] - 3.0 * rate) <= 1, (name, counts[name])
    assert quiet > 1000                         # and there are quiet steps to skip waiting for
