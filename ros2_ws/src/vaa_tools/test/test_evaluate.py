"""Estimate evaluation against simulator truth, its CLI, and the Mahony baseline.

The simulator bag is real (vaa_sim batch, hover, 12 s). Estimate bags are
synthetic: built from the truth messages, read here independently of
vaa_tools.evaluate (vaa_bag + rclpy deserialisation), with known
errors added, then written as real vaa_msgs/EstimatorState bags.
"""

import json
import math

import numpy as np
import pytest
import transforms3d.quaternions as t3q
from rclpy.serialization import deserialize_message, serialize_message
from sensor_msgs.msg import MagneticField

from vaa_bag import BagWriter, iter_messages
from vaa_msgs.msg import EstimatorState
from vaa_tools import baseline, cli, evaluate

G = 9.80665
B_NED = np.array([22.6e-6, 5.0e-6, -52.6e-6])     # [T] the simulator's default site
DECLINATION_DEG = math.degrees(math.atan2(5.0, 22.6))
FLU = np.array([1.0, -1.0, -1.0])                  # FRD <-> FLU: negate y and z


def _wxyz(q):
    return np.array([q.w, q.x, q.y, q.z])


def _set_q(field, q_wxyz):
    field.w, field.x, field.y, field.z = (float(v) for v in q_wxyz)


def _set_v(field, v):
    field.x, field.y, field.z = (float(c) for c in v)


def _v(field):
    return np.array([field.x, field.y, field.z])


def _axangle(axis, deg):
    return t3q.axangle2quat(axis, math.radians(deg))


@pytest.fixture(scope='module')
def truth(sim_bag):
    return evaluate.load_truth(sim_bag)


def write_estimates(bag_dir, truth_msgs, fill):
    """One EstimatorState per truth message; ``fill(t_rel, truth_msg, est_msg)`` sets it."""
    t0 = truth_msgs[0][0]
    with BagWriter(bag_dir) as bag:
        bag.add_topic('/uav/estimator/state', 'vaa_msgs/msg/EstimatorState')
        for stamp_ns, tm in truth_msgs:
            est = EstimatorState()
            est.header.stamp = tm.header.stamp
            est.header.frame_id = 'ned'
            est.status = EstimatorState.STATUS_OK
            est.initialized = True
            fill((stamp_ns - t0) * 1e-9, tm, est)
            bag.write('/uav/estimator/state', serialize_message(est), stamp_ns)
    return bag_dir


VEL_OFFSET = np.array([0.06, 0.0, 0.08])         # |.| = 0.1 m/s
BODY_VEL_OFFSET = np.array([0.0, 0.2, 0.0])      # 0.2 m/s
WIND_OFFSET = np.array([0.3, 0.4, 0.5])          # horizontal 0.5 m/s
GYRO_BIAS_OFFSET = np.array([0.001, 0.002, 0.002])   # 0.003 rad/s
ACCEL_BIAS_OFFSET = np.array([0.0, 0.0, -0.02])      # 0.02 m/s^2


def fill_known_errors(t, tm, est):
    """Attitude 1 deg about body x, fixed vector offsets; uninitialised and wild before 2 s."""
    q = t3q.qmult(_wxyz(tm.attitude), _axangle([1, 0, 0], 1.0))
    for field in (est.attitude, est.attitude_body_filter, est.attitude_inertial_filter):
        _set_q(field, q)
    _set_v(est.velocity_world, _v(tm.velocity) + VEL_OFFSET)
    _set_v(est.velocity_body, _v(tm.velocity_air_body) + BODY_VEL_OFFSET)
    _set_v(est.wind_world, _v(tm.wind) + WIND_OFFSET)
    _set_v(est.gyro_bias, _v(tm.gyro_bias) + GYRO_BIAS_OFFSET)
    _set_v(est.accel_bias, _v(tm.accel_bias) + ACCEL_BIAS_OFFSET)
    est.drag_coefficient = tm.drag_coefficient + 0.01
    if t < 2.0:
        est.initialized = False
        _set_q(est.attitude, _axangle([0, 1, 0], 90.0))
        _set_v(est.velocity_world, [5.0, 5.0, 5.0])


@pytest.fixture(scope='module')
def known_error_bag(tmp_path_factory, truth_msgs):
    return write_estimates(tmp_path_factory.mktemp('eval') / 'known', truth_msgs,
                           fill_known_errors)


@pytest.fixture(scope='module')
def yaw_offset_bag(tmp_path_factory, truth_msgs):
    def fill(t, tm, est):
        _set_q(est.attitude, t3q.qmult(_axangle([0, 0, 1], 5.0), _wxyz(tm.attitude)))
        est.velocity_world = tm.velocity
        est.velocity_body = tm.velocity_air_body
        est.wind_world = tm.wind
        est.gyro_bias = tm.gyro_bias
        est.accel_bias = tm.accel_bias
        est.drag_coefficient = tm.drag_coefficient

    return write_estimates(tmp_path_factory.mktemp('eval') / 'yaw5', truth_msgs, fill)


# --------------------------------------------------------------------------- quaternion helpers
def test_vectorised_quaternion_helpers_agree_with_transforms3d():
    rng = np.random.default_rng(3)
    p = evaluate.quat_normalize(rng.normal(size=(50, 4)))
    q = evaluate.quat_normalize(rng.normal(size=(50, 4)))
    pq = evaluate.quat_multiply(p, q)
    mats = evaluate.quat_to_matrix(q)
    angles = evaluate.quat_angle(q)
    for i in range(50):
        np.testing.assert_allclose(pq[i], t3q.qmult(p[i], q[i]), atol=1e-12)
        np.testing.assert_allclose(mats[i], t3q.quat2mat(q[i]), atol=1e-12)
        ang = t3q.quat2axangle(q[i])[1]
        assert angles[i] == pytest.approx(min(ang, 2 * math.pi - ang), abs=1e-9)
    np.testing.assert_allclose(evaluate.quat_multiply(evaluate.quat_conjugate(q), q),
                               np.tile([1.0, 0, 0, 0], (50, 1)), atol=1e-12)


def test_slerp_halfway_between_two_yaws_is_the_middle_yaw_on_the_short_arc():
    q0 = _axangle([0, 0, 1], 10.0)[None]
    q1 = -_axangle([0, 0, 1], 30.0)[None]          # the same rotation, other sign
    mid = evaluate.quat_slerp(q0, q1, np.array([0.5]))
    assert math.degrees(evaluate.quat_angle(mid)[0]) == pytest.approx(20.0, abs=1e-9)


def test_yaw_errors_wrap_to_minus_180_plus_180():
    q_true = np.tile([1.0, 0, 0, 0], (3, 1))
    q_est = np.stack([_axangle([0, 0, 1], d) for d in (190.0, -170.0, 179.0)])
    _, yaw, angle = evaluate.attitude_errors(q_true, q_est)
    np.testing.assert_allclose(yaw, [-170.0, -170.0, 179.0], atol=1e-9)
    np.testing.assert_allclose(angle, [170.0, 170.0, 179.0], atol=1e-9)


# --------------------------------------------------------------------------- loading
def test_load_truth_reads_the_same_values_as_rclpy_deserialisation(truth, truth_msgs):
    assert len(truth) == len(truth_msgs) == 2401
    np.testing.assert_array_equal(truth.stamp_ns, [s for s, _ in truth_msgs])
    np.testing.assert_allclose(truth.q_ned_frd, [_wxyz(m.attitude) for _, m in truth_msgs],
                               atol=1e-12)
    np.testing.assert_array_equal(truth.velocity_ned, [_v(m.velocity) for _, m in truth_msgs])
    np.testing.assert_array_equal(truth.velocity_air_frd,
                                  [_v(m.velocity_air_body) for _, m in truth_msgs])
    np.testing.assert_array_equal(truth.gyro_bias_frd, [_v(m.gyro_bias) for _, m in truth_msgs])


def test_the_hover_truth_starts_on_the_ground_and_ends_one_metre_up_in_ned(truth):
    np.testing.assert_allclose(truth.position_ned[0], [0.0, 0.0, 0.0], atol=1e-9)
    assert truth.position_ned[-1, 2] == pytest.approx(-1.0, abs=0.05)   # up is -z in NED
    assert truth.t[-1] - truth.t[0] == pytest.approx(12.0, abs=0.01)


def test_load_estimates_reads_the_fields_and_the_initialised_flag(known_error_bag, truth):
    est = evaluate.load_estimates(known_error_bag)
    assert len(est) == len(truth)
    t = (est.stamp_ns - truth.stamp_ns[0]) * 1e-9
    np.testing.assert_array_equal(est.initialized, t >= 2.0)
    np.testing.assert_allclose(est.velocity_world_ned[-1] - truth.velocity_ned[-1], VEL_OFFSET,
                               atol=1e-12)
    np.testing.assert_allclose(est.drag_coefficient[-1], 0.06, atol=1e-12)


def test_loading_a_missing_bag_or_topic_raises_evaluation_errors(tmp_path, sim_bag):
    with pytest.raises(evaluate.EvaluationError, match='not a rosbag2 bag'):
        evaluate.load_truth(tmp_path / 'nothing')
    with pytest.raises(evaluate.EvaluationError, match='has no topic /uav/estimator/state'):
        evaluate.load_estimates(sim_bag)
    with pytest.raises(evaluate.EvaluationError, match='expected vaa_msgs/msg/EstimatorState'):
        evaluate.load_estimates(sim_bag, topic='/sim/truth')


# --------------------------------------------------------------------------- metrics
def test_metrics_recover_a_one_degree_roll_error_and_known_vector_offsets(known_error_bag, truth):
    m = evaluate.metrics(truth, evaluate.load_estimates(known_error_bag))
    t = (truth.stamp_ns - truth.stamp_ns[0]) * 1e-9
    assert m['samples'] == np.count_nonzero(t >= 10.0)
    assert m['tilt_rms_deg'] == pytest.approx(1.0, abs=1e-6)
    assert m['max_tilt_deg'] == pytest.approx(1.0, abs=1e-6)
    assert m['yaw_rms_deg'] == pytest.approx(0.0, abs=1e-6)
    assert m['attitude_rms_deg'] == pytest.approx(1.0, abs=1e-6)
    assert m['velocity_world_rms'] == pytest.approx(0.1, abs=1e-9)
    assert m['velocity_body_rms'] == pytest.approx(0.2, abs=1e-9)
    assert m['wind_horizontal_rms'] == pytest.approx(0.5, abs=1e-9)
    assert m['gyro_bias_rms'] == pytest.approx(0.003, abs=1e-9)
    assert m['accel_bias_rms'] == pytest.approx(0.02, abs=1e-9)
    assert m['drag_coefficient_rms'] == pytest.approx(0.01, abs=1e-9)


def test_metrics_skip_uninitialised_samples_and_honour_end_and_windows(known_error_bag, truth):
    est = evaluate.load_estimates(known_error_bag)
    t = (truth.stamp_ns - truth.stamp_ns[0]) * 1e-9
    m = evaluate.metrics(truth, est, start=0.0)
    assert m['samples'] == np.count_nonzero(t >= 2.0)            # the 90 deg start is skipped
    assert m['max_tilt_deg'] == pytest.approx(1.0, abs=1e-6)
    m = evaluate.metrics(truth, est, start=0.0, end=4.0, windows=[(3.0, 3.5), (1.0, 2.5)])
    assert m['samples'] == np.count_nonzero(((t >= 3.0) & (t < 3.5)) | ((t >= 2.0) & (t < 2.5)))
    m = evaluate.metrics(truth, est, start=100.0)
    assert m['samples'] == 0 and math.isnan(m['tilt_rms_deg'])


def test_a_pure_five_degree_yaw_offset_is_yaw_error_only(yaw_offset_bag, truth):
    m = evaluate.metrics(truth, evaluate.load_estimates(yaw_offset_bag), start=0.0)
    assert m['yaw_rms_deg'] == pytest.approx(5.0, abs=1e-6)
    assert m['max_yaw_deg'] == pytest.approx(5.0, abs=1e-6)
    assert m['tilt_rms_deg'] == pytest.approx(0.0, abs=1e-5)
    assert m['attitude_rms_deg'] == pytest.approx(5.0, abs=1e-6)
    assert m['velocity_world_rms'] == pytest.approx(0.0, abs=1e-12)


def test_estimate_heading_east_of_the_truth_is_a_positive_yaw_error():
    q_true = _axangle([0, 0, 1], 30.0)[None]
    q_est = _axangle([0, 0, 1], 35.0)[None]          # +yaw about NED down = turned east
    _, yaw, _ = evaluate.attitude_errors(q_true, q_est)
    assert yaw[0] == pytest.approx(5.0)


def _rotating_truth(stamp_ns, rate_deg_s):
    """Truth turning about down at a constant rate, accelerating north at 1 m/s^2."""
    t = (stamp_ns - stamp_ns[0]) * 1e-9
    n = len(t)
    q = np.stack([_axangle([0, 0, 1], rate_deg_s * ti) for ti in t])
    v = np.stack([t, np.zeros(n), np.zeros(n)], axis=1)
    z3 = np.zeros((n, 3))
    return evaluate.Truth(stamp_ns=stamp_ns, t=stamp_ns * 1e-9, position_ned=z3,
                          velocity_ned=v, q_ned_frd=q, wind_ned=z3, velocity_air_frd=v,
                          gyro_bias_frd=z3, accel_bias_frd=z3, drag_coefficient=np.zeros(n))


def _estimates(stamp_ns, q, v, initialized=None):
    n = len(stamp_ns)
    z3 = np.zeros((n, 3))
    init = np.ones(n, dtype=bool) if initialized is None else initialized
    return evaluate.Estimates(
        stamp_ns=stamp_ns, t=stamp_ns * 1e-9, q_ned_frd=q, q_body_filter=q, q_inertial_filter=q,
        velocity_body_frd=v, velocity_world_ned=v, wind_ned=z3, gyro_bias=z3, accel_bias=z3,
        initialized=init, inertial_aiding=init, drag_coefficient=np.zeros(n))


def test_metrics_interpolate_truth_between_samples_and_match_stamps_within_half_a_ms():
    t0 = 1_767_225_600 * 10**9
    truth = _rotating_truth(t0 + np.arange(0, 2001) * 5_000_000, rate_deg_s=20.0)
    off = np.array([2_500_000] * 1000 + [300_000] * 999)             # midpoints, then near
    stamps = t0 + np.arange(0, 1999) * 5_000_000 + off
    t = (stamps - t0) * 1e-9
    q = np.stack([_axangle([0, 0, 1], 20.0 * ti) for ti in t])
    v = np.stack([t, np.zeros_like(t), np.zeros_like(t)], axis=1)
    al = evaluate.align(truth, stamps)
    assert al.valid.all()
    np.testing.assert_array_equal(al.exact, off <= evaluate.MATCH_TOLERANCE_NS)
    m = evaluate.metrics(truth, _estimates(stamps, q, v), start=0.0, end=5.0)
    assert m['samples'] == 1000
    assert m['yaw_rms_deg'] < 1e-9 and m['velocity_world_rms'] < 1e-12
    # 0.3 ms from a truth sample: the sample itself, 0.3 ms of 20 deg/s and 1 m/s^2 off.
    m = evaluate.metrics(truth, _estimates(stamps, q, v), start=5.1)
    assert m['yaw_rms_deg'] == pytest.approx(20.0 * 3e-4, rel=1e-6)
    assert m['velocity_world_rms'] == pytest.approx(3e-4, rel=1e-6)


def test_estimates_outside_the_truth_record_are_not_counted():
    t0 = 1_767_225_600 * 10**9
    truth = _rotating_truth(t0 + np.arange(0, 201) * 5_000_000, rate_deg_s=0.0)
    stamps = t0 + np.array([-10_000_000, 0, 500_000_000, 1_000_000_000, 1_010_000_000])
    q = np.tile([1.0, 0, 0, 0], (5, 1))
    al = evaluate.align(truth, stamps)
    np.testing.assert_array_equal(al.valid, [False, True, True, True, False])
    assert evaluate.metrics(truth, _estimates(stamps, q, np.zeros((5, 3))), 0.0)['samples'] == 3


# --------------------------------------------------------------------------- convergence
def _decaying(truth, err_deg, initialized=None):
    q = np.stack([t3q.qmult(qt, _axangle([1, 0, 0], e)) for qt, e in zip(truth.q_ned_frd,
                                                                          err_deg, strict=True)])
    return _estimates(truth.stamp_ns, q, np.zeros((len(truth), 3)), initialized)


def test_convergence_time_of_an_exponentially_decaying_error(truth):
    t = (truth.stamp_ns - truth.stamp_ns[0]) * 1e-9
    err = 10.0 * np.exp(-t / 2.0)                  # < 2 deg from t = 2 ln 5 = 3.219 s
    est = _decaying(truth, err)
    expected = 2.0 * math.log(5.0)
    assert evaluate.convergence_time(truth, est, 2.0) == pytest.approx(expected, abs=0.006)
    assert evaluate.convergence_time(truth, est, 2.0, 'tilt') == pytest.approx(expected, abs=0.006)
    assert evaluate.convergence_time(truth, est, 2.0, 'yaw') == 0.0   # roll error only


def test_convergence_time_is_after_the_last_excursion_and_inf_when_never_settled(truth):
    t = (truth.stamp_ns - truth.stamp_ns[0]) * 1e-9
    err = 10.0 * np.exp(-t / 2.0)
    spike = int(np.argmin(np.abs(t - 8.0)))
    err[spike] = 3.0
    assert evaluate.convergence_time(truth, _decaying(truth, err)) == pytest.approx(t[spike + 1])
    uninit = np.ones(len(t), dtype=bool)
    uninit[: int(np.argmin(np.abs(t - 5.0)))] = False
    assert evaluate.convergence_time(truth, _decaying(truth, 0.0 * t, uninit)) == pytest.approx(
        5.0, abs=0.006)
    assert evaluate.convergence_time(truth, _decaying(truth, 3.0 + 0.0 * t)) == math.inf
    with pytest.raises(ValueError, match='what must be one of'):
        evaluate.convergence_time(truth, _decaying(truth, err), what='roll')


# --------------------------------------------------------------------------- CLI
def test_vaa_evaluate_prints_an_aligned_table_and_returns_0(known_error_bag, sim_bag, capsys):
    assert cli.main(['evaluate', str(known_error_bag), '--truth', str(sim_bag)]) == 0
    out = capsys.readouterr().out
    rows = {line.split()[0]: line.split()[1:] for line in out.splitlines()
            if line.startswith('  ')}
    assert rows['tilt_rms_deg'] == ['1.000', 'deg']
    assert rows['velocity_world_rms'] == ['0.1000', 'm/s']
    # initialised from 2 s (the first sample after it: 2.004 s), and 1 deg < 2 deg from then on
    assert float(rows['attitude_convergence_s'][0]) == pytest.approx(2.0, abs=0.005)
    columns = {line.index(' deg') for line in out.splitlines() if line.endswith(' deg')}
    assert len(columns) == 1                                   # units in one column


def test_vaa_evaluate_json_is_one_object_with_null_for_missing_fields(sim_bag, capsys):
    assert cli.main(['evaluate', '--baseline', 'mahony', '--truth', str(sim_bag), '--json',
                     '--start', '10', '--end', '12']) == 0
    out = capsys.readouterr().out
    assert len(out.strip().splitlines()) == 1
    values = json.loads(out)
    assert values['velocity_world_rms'] is None               # the baseline has no velocity
    assert 0.0 < values['tilt_rms_deg'] < 1.0
    assert values['us_per_update'] > 0.0


def test_vaa_evaluate_reports_a_missing_topic_in_one_line_and_returns_1(sim_bag, capsys):
    assert cli.main(['evaluate', str(sim_bag), '--truth', str(sim_bag)]) == 1
    err = capsys.readouterr().err
    assert err.count('\n') == 1
    assert err.startswith('vaa evaluate: error:') and '/uav/estimator/state' in err


def test_vaa_evaluate_reports_a_missing_bag_and_rejects_bad_arguments(tmp_path, sim_bag, capsys):
    assert cli.main(['evaluate', str(tmp_path / 'none'), '--truth', str(sim_bag)]) == 1
    assert capsys.readouterr().err.count('\n') == 1
    assert cli.main(['evaluate', '--truth', str(sim_bag)]) == 2
    assert cli.main(['evaluate', str(sim_bag), '--truth', str(sim_bag), '--start', '5',
                     '--end', '4']) == 2


# --------------------------------------------------------------------------- Mahony baseline
def _synthetic_samples(q_ned_frd, seconds, gyro_bias_flu, rate=200.0):
    """Exact FLU readings of a vehicle at rest at ``q_ned_frd``: gravity, field, gyro bias."""
    r = t3q.quat2mat(q_ned_frd)
    n = int(seconds * rate)
    accel_flu = FLU * (r.T @ np.array([0.0, 0.0, -G]))       # specific force points up
    mag_flu = FLU * (r.T @ B_NED)
    stamp_ns = 1_767_225_600 * 10**9 + np.arange(n) * int(1e9 / rate)
    return baseline.ImuMagSamples(stamp_ns, np.tile(gyro_bias_flu, (n, 1)),
                                  np.tile(accel_flu, (n, 1)), np.tile(mag_flu, (n, 1)))


def _ypr(yaw, pitch, roll):
    return t3q.qmult(t3q.qmult(_axangle([0, 0, 1], yaw), _axangle([0, 1, 0], pitch)),
                     _axangle([1, 0, 0], roll))


def test_a_level_vehicle_facing_magnetic_north_is_yaw_90_about_up_in_ahrs_frame():
    q_m_flu = _axangle([0, 0, 1], 90.0)        # what ahrs' am2q gives for that reading
    np.testing.assert_allclose(baseline.mahony_to_q_ned_frd(q_m_flu, 0.0), [1.0, 0, 0, 0],
                               atol=1e-12)


def test_mahony_converts_a_known_constant_attitude_to_q_ned_frd():
    q_true = _ypr(130.0, -5.0, 10.0)
    bias_flu = np.array([0.01, -0.005, 0.008])
    est, us = baseline.mahony_filter(_synthetic_samples(q_true, 40.0, bias_flu))
    assert est.initialized.all()
    _, _, first = evaluate.attitude_errors(q_true[None], est.q_ned_frd[:1])
    assert first[0] < 1e-6                          # the TRIAD start, frame conversion only
    tilt, yaw, angle = evaluate.attitude_errors(np.tile(q_true, (len(est), 1)), est.q_ned_frd)
    # The bias pulls it off by up to 1 deg, then it settles (yaw slowest, about 40 s).
    assert angle.max() < 2.0
    assert angle[-1] < 0.1 and abs(yaw[-1]) < 0.1 and tilt[-1] < 0.05
    np.testing.assert_allclose(est.gyro_bias[-1], FLU * bias_flu, atol=1e-3)   # FRD
    assert np.all(est.q_ned_frd[:, 0] >= 0.0)
    assert 0.0 < us < 10_000.0


def test_madgwick_converts_a_known_constant_attitude_to_q_ned_frd():
    q_true = _ypr(-70.0, 8.0, -4.0)
    est, us = baseline.madgwick_filter(_synthetic_samples(q_true, 5.0, [0.0, 0.0, 0.0]))
    assert est.initialized.all()
    tilt, yaw, angle = evaluate.attitude_errors(np.tile(q_true, (len(est), 1)), est.q_ned_frd)
    assert angle[0] < 1e-6                          # the TRIAD start, frame conversion only
    assert angle.max() < 1e-3                       # exact readings, no bias: it stays there
    assert np.isnan(est.gyro_bias).all()            # Madgwick has no bias state
    assert 0.0 < us < 10_000.0


def test_madgwick_follows_a_turn_in_the_right_direction():
    q0 = _ypr(10.0, 0.0, 0.0)
    s = _synthetic_samples(q0, 2.0, [0.0, 0.0, 0.0])
    # turn at 0.5 rad/s about FRD z (down) = -0.5 about FLU z, readings kept consistent
    n = len(s.stamp_ns)
    for k in range(n):
        qk = _ypr(10.0 + math.degrees(0.5 * k / 200.0), 0.0, 0.0)
        r = t3q.quat2mat(qk)
        s.accel_flu[k] = FLU * (r.T @ np.array([0.0, 0.0, -G]))
        s.mag_flu[k] = FLU * (r.T @ B_NED)
        s.gyro_flu[k] = FLU * np.array([0.0, 0.0, 0.5])
    est, _ = baseline.madgwick_filter(s)
    q_end = _ypr(10.0 + math.degrees(0.5 * (n - 1) / 200.0), 0.0, 0.0)
    _, _, angle = evaluate.attitude_errors(q_end[None], est.q_ned_frd[-1:])
    assert angle[0] < 0.5


def test_mahony_heading_without_the_declination_is_magnetic():
    q_true = _ypr(0.0, 0.0, 0.0)
    est, _ = baseline.mahony_filter(_synthetic_samples(q_true, 0.05, [1e-3, 0, 0]),
                                    declination_deg=0.0)
    _, yaw, _ = evaluate.attitude_errors(q_true[None], est.q_ned_frd[:1])
    assert yaw[0] == pytest.approx(-DECLINATION_DEG, abs=1e-6)   # true north minus D


def test_mahony_holds_its_attitude_through_a_nan_imu_sample():
    q_true = _ypr(-40.0, 3.0, -7.0)
    s = _synthetic_samples(q_true, 2.0, [1e-3, 2e-3, -1e-3])
    s.accel_flu[100] = np.nan
    est, _ = baseline.mahony_filter(s)
    assert np.isfinite(est.q_ned_frd).all()
    np.testing.assert_array_equal(est.q_ned_frd[100], est.q_ned_frd[99])


def test_load_imu_mag_holds_the_latest_magnetometer_sample(sim_bag):
    s = baseline.load_imu_mag(sim_bag)
    mags = [deserialize_message(m.data, MagneticField)
            for m in iter_messages(sim_bag) if m.topic == '/uav/mag']
    stamps = np.array([m.header.stamp.sec * 10**9 + m.header.stamp.nanosec for m in mags])
    for k in (0, 1, 2, 7, 500, len(s.stamp_ns) - 1):
        j = np.flatnonzero(stamps <= s.stamp_ns[k])[-1]
        np.testing.assert_array_equal(s.mag_flu[k], _v(mags[j].magnetic_field))
    assert len(s.stamp_ns) == 2401 and np.isfinite(s.mag_flu).all()


def test_mahony_on_the_hover_bag_has_sub_degree_tilt_and_the_hard_iron_heading_error(
        sim_bag, truth):
    est, us = baseline.run_mahony(sim_bag)
    m = evaluate.metrics(truth, est, start=10.0)
    # Measured (seed 1): tilt RMS 0.23 deg, max 0.31 deg; yaw RMS 4.3 deg.
    assert m['tilt_rms_deg'] < 0.5 and m['max_tilt_deg'] < 1.0
    # No magnetometer calibration: on the ground, the hard iron (2, -1.5) uT FRD of the
    # simulated HMC5883L turns the field by D - atan2(5.0 - 1.5, 22.6 + 2.0) = +4.4 deg.
    landed = evaluate.metrics(truth, est, start=0.0, end=0.9)
    expected = DECLINATION_DEG - math.degrees(math.atan2(5.0 - 1.5, 22.6 + 2.0))
    assert landed['yaw_rms_deg'] == pytest.approx(expected, abs=0.3)
    assert 2.0 < m['yaw_rms_deg'] < 6.0
    initial_bias = np.linalg.norm(truth.gyro_bias_frd[0])      # about 0.025 rad/s
    assert m['gyro_bias_rms'] < 0.25 * initial_bias
    assert 0.0 < us < 10_000.0


def test_the_core_timing_runs_every_imu_step_and_names_a_missing_topic(sim_bag):
    from vaa_estimator.ros_replay import ReplayError, time_core

    topics = {'imu': '/uav/imu', 'mag': '/uav/mag', 'mocap': '/uav/mocap/pose'}
    us = time_core(sim_bag, topics)
    assert 1.0 < us < 10_000.0                    # a time per step, not a total or zero
    with pytest.raises(ReplayError, match='/uav/nothing'):
        time_core(sim_bag, {**topics, 'mocap': '/uav/nothing'})


# --------------------------------------------------------------------------- without the mag
@pytest.mark.parametrize('run', [baseline.mahony_filter, baseline.madgwick_filter])
def test_the_baselines_without_the_magnetometer_never_read_it_and_get_the_tilt(run):
    q_true = _ypr(130.0, -6.0, 9.0)
    samples = _synthetic_samples(q_true, 3.0, [0.0, 0.0, 0.0])
    rng = np.random.default_rng(5)
    garbage = baseline.ImuMagSamples(samples.stamp_ns, samples.gyro_flu, samples.accel_flu,
                                     rng.normal(size=samples.mag_flu.shape) * 1e-4)
    blind = baseline.ImuMagSamples(samples.stamp_ns, samples.gyro_flu, samples.accel_flu,
                                   np.full(samples.mag_flu.shape, np.nan))
    est, us = run(garbage, use_mag=False)
    np.testing.assert_array_equal(est.q_ned_frd, run(blind, use_mag=False)[0].q_ned_frd)
    assert est.initialized.all() and 0.0 < us < 10_000.0
    tilt, _, _ = evaluate.attitude_errors(np.tile(q_true, (len(est), 1)), est.q_ned_frd,
                                          heading_free_tilt=True)
    assert tilt.max() < 1e-3                     # acc2q start, exact readings: it stays there
    world_tilt, _, _ = evaluate.attitude_errors(q_true[None], est.q_ned_frd[:1])
    assert world_tilt[0] > 5.0                   # the arbitrary heading turns the down axis
    assert not run(blind)[0].initialized.any()   # with the magnetometer, a NaN field holds it


def test_vaa_evaluate_baseline_without_the_magnetometer_scores_no_yaw(sim_bag, capsys):
    assert cli.main(['evaluate', '--baseline', 'mahony', '--no-mag', '--truth', str(sim_bag),
                     '--json']) == 0
    values = json.loads(capsys.readouterr().out)
    assert 'IMU only, no magnetometer' in values['estimate']
    assert values['yaw_rms_deg'] is None and values['attitude_rms_deg'] is None
    assert 0.0 < values['tilt_rms_deg'] < 1.0


# --------------------------------------------------------------------------- declination
def _fix_bag(path, fixes, custom=None):
    from sensor_msgs.msg import NavSatFix

    with BagWriter(path, custom_data=custom) as bag:
        bag.add_topic('/uav/gps/fix', 'sensor_msgs/msg/NavSatFix')
        for k, (status, lat, lon) in enumerate(fixes):
            msg = NavSatFix()
            msg.header.stamp.sec = 100 + k
            msg.status.status = status
            msg.latitude, msg.longitude, msg.altitude = lat, lon, 500.0
            bag.write('/uav/gps/fix', serialize_message(msg), (100 + k) * 10**9)
    return path


def test_the_declination_of_a_flight_is_the_logs_else_the_wmm_at_the_first_fix(tmp_path,
                                                                                sim_bag):
    fixes = [(-1, 0.0, 0.0), (0, -35.3, 149.1), (0, 47.4, 8.5)]
    value, source = baseline.bag_declination_deg(_fix_bag(tmp_path / 'canberra', fixes))
    assert value == pytest.approx(12.6, abs=0.3) and 'WMM' in source   # Canberra: about 12.6 E
    zurich = [(0, 47.4, 8.5)]
    now, _ = baseline.bag_declination_deg(_fix_bag(tmp_path / 'z25', zurich))
    then, source = baseline.bag_declination_deg(_fix_bag(
        tmp_path / 'z19', zurich, {'vaa.import.utc_start_s': '1561939200'}))   # 2019-07-01
    assert now == pytest.approx(3.4, abs=0.3) and then == pytest.approx(2.7, abs=0.3)
    assert '2019.5' in source
    logged, source = baseline.bag_declination_deg(_fix_bag(
        tmp_path / 'param', zurich, {'vaa.import.mag_declination_rad': '-0.1'}))
    assert logged == pytest.approx(math.degrees(-0.1)) and 'parameter' in source
    assert baseline.bag_declination_deg(sim_bag) == (baseline.DEFAULT_DECLINATION_DEG,
                                                     'the simulated site')
    none, source = baseline.bag_declination_deg(_fix_bag(tmp_path / 'nofix', [(-1, 0, 0)]))
    assert none == 0.0 and '0 used' in source
