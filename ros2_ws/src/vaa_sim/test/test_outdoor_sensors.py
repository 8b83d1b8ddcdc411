"""The outdoor sensor models: a GPS receiver with latency and a wandering fix, rotor vibration."""

import math

import numpy as np
import pytest
from rosbags.typesys import Stores, get_typestore

from vaa_sim import ros_batch, scenario
from vaa_sim.conversions import SimEncoder
from vaa_sim.params import (
    GRAVITY,
    ImuParams,
    MagParams,
    MocapParams,
    ParameterError,
    SimParams,
    VehicleParams,
)
from vaa_sim.quadrotor import Quadrotor
from vaa_sim.sensors import Gps, Vibration, local_to_geodetic
from vaa_sim.simulation import Simulation

GPS = MocapParams(gps_enabled=True, gps_rate=5.0, gps_latency=0.1, gps_velocity_noise_std=0.08,
                  gps_vertical_velocity_noise_std=0.15, gps_position_error_std=0.5,
                  gps_vertical_position_error_std=1.0, gps_position_error_time_constant=10.0,
                  ground_position='gps')
HOVER_SPEED = math.sqrt(VehicleParams().hover_thrust / 4.0 / VehicleParams().thrust_coefficient)
STORE = get_typestore(Stores.ROS2_JAZZY)


def _run(params: SimParams, seconds: float, seed: int = 0):
    sim = Simulation(params, np.random.default_rng(seed))
    outs = [sim.step([0.0] * 4, False) for _ in range(int(round(seconds * params.physics_rate)))]
    return sim, outs


def test_a_gps_solution_is_stamped_when_measured_and_delivered_a_latency_later():
    _, outs = _run(SimParams(mocap=GPS), 4.0)
    delivered = [(out.t, out.gps) for out in outs if out.gps is not None]
    stamps = [g.t for _, g in delivered]
    assert len(delivered) == 20                     # 5 Hz for 4 s, the last one 0.1 s late
    np.testing.assert_allclose(np.diff(stamps), 0.2, atol=1.1e-3)
    for t_out, g in delivered:
        assert t_out - g.t == pytest.approx(0.1, abs=1.1e-3)
        assert g.t_delivery == pytest.approx(g.t + 0.1)


def test_without_vicon_no_mocap_pose_is_produced_and_the_ground_position_needs_the_gps():
    _, outs = _run(SimParams(mocap=GPS), 1.0)
    assert not any(out.mocap for out in outs)
    with pytest.raises(ParameterError, match='needs gps_enabled'):
        MocapParams(ground_position='gps').validate()
    with pytest.raises(ParameterError, match="not 'vicon' or 'gps'"):
        MocapParams(ground_position='lidar').validate()


def test_the_gps_velocity_noise_has_its_horizontal_and_vertical_standard_deviations():
    gps = Gps(GPS, np.random.default_rng(1), np.random.default_rng(2))
    v = np.array([gps.sample(k * 0.2, (0.0, 0.0, 0.0), (1.0, -2.0, 0.5)).velocity_ned
                  for k in range(20000)])
    np.testing.assert_allclose(v.mean(axis=0), (1.0, -2.0, 0.5), atol=0.005)
    np.testing.assert_allclose(v.std(axis=0), (0.08, 0.08, 0.15), rtol=0.05)


def test_the_position_error_drifts_from_zero_as_a_gauss_markov_process_of_its_std_and_time():
    """Over many receivers: std of e(t) - e(0) is sigma sqrt(2 (1 - exp(-t / tau))) per axis."""
    errors = []
    for seed in range(300):
        gps = Gps(GPS, np.random.default_rng(seed), np.random.default_rng(10_000 + seed))
        track = [gps.sample(k * 0.2, (0.0, 0.0, 0.0), (0.0, 0.0, 0.0)).position_ned
                 for k in range(101)]
        errors.append(np.array(track))
    errors = np.array(errors)                       # (receiver, sample, axis)
    sigma = np.array([0.5, 0.5, 1.0])
    for k in (1, 5, 100):                           # 0.02, 0.1 and 2 correlation times
        expected = sigma * math.sqrt(2.0 * (1.0 - math.exp(-0.2 * k / 10.0)))
        np.testing.assert_allclose(errors[:, k].std(axis=0), expected, rtol=0.15)
    assert np.all(errors[:, 0] == 0.0)              # the first fix of the origin is home
    # slowly varying: consecutive fixes differ by far less than the error itself
    steps = np.diff(errors, axis=1)
    assert steps.std() < 0.25 * errors[:, -1].std()


def test_the_fix_is_the_local_position_in_wgs84_degrees_about_home():
    """Checked with the standard series for the length of a degree, not the code's radii."""
    lat0, lon0, h0 = -35.2777, 149.1185, 580.0
    lat, lon, h = local_to_geodetic((lat0, lon0, h0), (100.0, -50.0, -3.0))
    phi = math.radians(lat0)
    m_per_deg_lat = 111132.954 - 559.822 * math.cos(2 * phi) + 1.175 * math.cos(4 * phi)
    m_per_deg_lon = (111412.84 * math.cos(phi) - 93.5 * math.cos(3 * phi)
                     + 0.118 * math.cos(5 * phi))
    assert (lat - lat0) * m_per_deg_lat == pytest.approx(100.0, abs=0.01)
    assert (lon - lon0) * m_per_deg_lon == pytest.approx(-50.0, abs=0.01)
    assert h == pytest.approx(583.0)


def test_the_fix_and_the_ground_pose_decode_with_an_independent_reader():
    gps = Gps(GPS, np.random.default_rng(3), np.random.default_rng(4))
    sample = gps.sample(1.0, (2.0, -1.0, -1.5), (0.0, 0.0, 0.0))
    enc = SimEncoder(ImuParams(), MagParams())
    fix = STORE.deserialize_cdr(enc.gps_fix(sample, 1000.25), 'sensor_msgs/msg/NavSatFix')
    assert (fix.header.stamp.sec, fix.header.stamp.nanosec) == (1000, 250_000_000)
    assert (fix.status.status, fix.status.service) == (0, 1)       # STATUS_FIX, SERVICE_GPS
    assert (fix.latitude, fix.longitude, fix.altitude) == (sample.latitude, sample.longitude,
                                                           sample.altitude)
    np.testing.assert_allclose(np.diag(fix.position_covariance.reshape(3, 3)),
                               (0.25, 0.25, 1.0))
    assert fix.position_covariance_type == 2                       # DIAGONAL_KNOWN
    pose = STORE.deserialize_cdr(enc.gps_pose(sample, 1000.25), 'geometry_msgs/msg/PoseStamped')
    p = pose.pose.position
    np.testing.assert_allclose((p.y, p.x, -p.z), sample.position_ned)   # ENU of the NED fix
    q = pose.pose.orientation
    assert (q.x, q.y, q.z, q.w) == (0.0, 0.0, 0.0, 0.0)            # no attitude from a GPS


def test_one_rotor_shakes_the_accelerometer_at_its_aliased_frequency_with_the_boxcar_gain():
    params = ImuParams(vibration_accel_amplitude=(2.0, 0.0, 0.0))
    vib = Vibration(params, HOVER_SPEED, np.random.default_rng(5))
    n = 4000
    x = np.array([vib.sample((HOVER_SPEED, 0.0, 0.0, 0.0))[0][0] for _ in range(n)])
    f = HOVER_SPEED / (2.0 * math.pi)                              # about 104 Hz
    half = HOVER_SPEED * params.rate ** -1 / 2.0
    gain = math.sin(half) / half                                   # the 5 ms boxcar mean
    assert x.std() == pytest.approx(2.0 * gain / math.sqrt(2.0), rel=0.02)
    spectrum = np.abs(np.fft.rfft(x))
    peak = np.fft.rfftfreq(n, 1.0 / params.rate)[int(np.argmax(spectrum))]
    assert peak == pytest.approx(abs(f - params.rate * round(f / params.rate)), abs=0.1)


def test_vibration_grows_with_the_rotor_speed_squared_and_stops_with_the_motors():
    params = ImuParams(vibration_accel_noise_std=1.0, vibration_gyro_noise_std=0.02)
    vib = Vibration(params, HOVER_SPEED, np.random.default_rng(6))
    hover = np.array([vib.sample([HOVER_SPEED] * 4)[0] for _ in range(5000)])
    half = np.array([vib.sample([HOVER_SPEED / 2.0] * 4)[0] for _ in range(5000)])
    np.testing.assert_allclose(hover.std(axis=0), 1.0, rtol=0.05)
    np.testing.assert_allclose(half.std(axis=0), 0.25, rtol=0.05)
    gyro = np.array([vib.sample([HOVER_SPEED] * 4)[1] for _ in range(5000)])
    np.testing.assert_allclose(gyro.std(axis=0), 0.02, rtol=0.05)
    assert vib.sample([0.0] * 4) == ([0.0, 0.0, 0.0], [0.0, 0.0, 0.0])
    assert not ImuParams().vibrates                                # off unless configured


def test_turning_the_gps_on_changes_no_other_sensor_noise():
    base = SimParams(mocap=MocapParams(dropout_rate=0.0))
    loud = SimParams(mocap=GPS)
    _, plain = _run(base, 0.5, seed=7)
    _, outdoor = _run(loud, 0.5, seed=7)
    imu = [(o.imu.accel_frd, o.imu.gyro_frd) for o in plain if o.imu is not None]
    imu2 = [(o.imu.accel_frd, o.imu.gyro_frd) for o in outdoor if o.imu is not None]
    assert len(imu) == len(imu2) > 90
    for (a, g), (a2, g2) in zip(imu, imu2, strict=True):
        np.testing.assert_array_equal(a, a2)
        np.testing.assert_array_equal(g, g2)
    mags = [o.mag[1] for o in plain if o.mag is not None]
    mags2 = [o.mag[1] for o in outdoor if o.mag is not None]
    np.testing.assert_array_equal(np.array(mags), np.array(mags2))


def test_a_touchdown_with_thrust_above_the_weight_lifts_off_again_without_spinning():
    """The touchdown step's snap-to-level rate is for the IMU, not the state a lift-off keeps."""
    p = VehicleParams()
    vehicle = Quadrotor(p, (0.0, 0.0, -0.005), 0.0, (0.0, 0.0, 0.4))
    tilt = math.radians(8.0)
    vehicle.q = [math.cos(tilt / 2.0), math.sin(tilt / 2.0), 0.0, 0.0]
    thrust = [p.mass * GRAVITY / 4.0 * 1.03] * 4
    vehicle.thrust = list(thrust)
    touched = False
    for _ in range(300):
        vehicle.step(0.001, thrust, True, (0.0, 0.0, 0.0))
        touched = touched or vehicle.landed
        if touched and not vehicle.landed:
            assert max(abs(w) for w in vehicle.w) < 1.0, vehicle.w
    assert touched and not vehicle.landed and vehicle.p[2] < 0.0     # it bounced and climbs


def test_the_outdoor_batch_bag_has_the_5_hz_fix_velocity_and_ground_pose_0_1_s_late(tmp_path):
    out = tmp_path / 'outdoor'
    sc = scenario.load('outdoor')
    assert sc.sim.mocap.ground_position == 'gps' and sc.sim.imu.vibrates
    ros_batch.run_batch(sc, 3.0, 1, out)
    from rosbags.highlevel import AnyReader
    with AnyReader([out]) as reader:
        topics = {c.topic: c for c in reader.connections}
        got = {}
        for topic in ('/uav/gps/fix', '/uav/gps/velocity', '/gs/mocap/pose'):
            got[topic] = [(t * 1e-9, reader.deserialize(raw, topics[topic].msgtype))
                          for _, t, raw in reader.messages(connections=[topics[topic]])]
    for topic, msgs in got.items():
        assert len(msgs) in (14, 15), topic                        # 5 Hz, the last 0.1 s late
        for t_log, m in msgs:
            stamp = m.header.stamp.sec + m.header.stamp.nanosec * 1e-9
            assert t_log - stamp == pytest.approx(0.1, abs=1.1e-3), topic
    assert all(m.pose.orientation.w == 0.0 for _, m in got['/gs/mocap/pose'])
