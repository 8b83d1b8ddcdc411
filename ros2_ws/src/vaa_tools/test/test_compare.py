"""Scores against the autopilot's estimate: phases, sampling, evaluate --reference, compare.

The flight bags are real: a 12 s vaa sim hover, and an "imported-like" copy
of it without /sim/truth whose /reference/odom is the simulator's truth as
nav_msgs/Odometry (the import contract's convention: map ENU, base_link FLU,
body ground velocity). References with known errors are built here from the
truth messages (read with rclpy, converted with this file's own matrices, not
vaa_common.frames) and written with vaa_bag.BagWriter.
"""

import json
import math

import matplotlib

matplotlib.use('Agg')

import numpy as np  # noqa: E402
import pytest  # noqa: E402
import transforms3d.euler as te  # noqa: E402
import transforms3d.quaternions as t3q  # noqa: E402
from nav_msgs.msg import Odometry  # noqa: E402
from rclpy.serialization import serialize_message  # noqa: E402

from vaa_bag import BagWriter, iter_messages  # noqa: E402
from vaa_msgs.msg import EstimatorState  # noqa: E402
from vaa_tools import baseline, cli, compare, compare_cmd, evaluate, plot, report  # noqa: E402

M_ENU_NED = np.array([[0.0, 1.0, 0.0], [1.0, 0.0, 0.0], [0.0, 0.0, -1.0]])
F_FLU_FRD = np.diag([1.0, -1.0, -1.0])
T0 = 1_767_225_600 * 10**9


def _axangle(axis, deg):
    return t3q.axangle2quat(axis, math.radians(deg))


def _wxyz(q):
    return np.array([q.w, q.x, q.y, q.z])


def _v(field):
    return np.array([field.x, field.y, field.z])


def _set(field, values):
    for name, value in zip('xyz', values, strict=True):
        setattr(field, name, float(value))


# --------------------------------------------------------------------------- bags
@pytest.fixture(scope='module')
def flight_bag(tmp_path_factory, sim_bag):
    """The sim bag as an import would write it: no /sim/truth, the truth as /reference/odom."""
    out = tmp_path_factory.mktemp('cmp') / 'imported'
    custom = {'vaa.import.mag_declination_rad': repr(math.radians(
        baseline.DEFAULT_DECLINATION_DEG)), 'vaa.import.autopilot': 'px4'}
    with BagWriter(out, custom_data=custom) as bag:
        added = set()
        for m in iter_messages(sim_bag):
            if m.topic == '/sim/truth':
                continue
            topic = '/reference/odom' if m.topic == '/sim/truth/odom' else m.topic
            if topic not in added:
                bag.add_topic(topic, m.type)
                added.add(topic)
            bag.write(topic, m.data, m.log_time_ns)
    return out


def _odometry(stamp, q_ned_frd, v_ned, p_ned):
    """nav_msgs/Odometry (map ENU, base_link FLU, body ground velocity) by this file's math."""
    r_ned_frd = t3q.quat2mat(q_ned_frd)
    msg = Odometry()
    msg.header.stamp.sec, msg.header.stamp.nanosec = stamp.sec, stamp.nanosec   # a copy
    msg.header.frame_id = 'map'
    msg.child_frame_id = 'base_link'
    w, x, y, z = t3q.mat2quat(M_ENU_NED @ r_ned_frd @ F_FLU_FRD)
    o = msg.pose.pose.orientation
    o.w, o.x, o.y, o.z = float(w), float(x), float(y), float(z)
    _set(msg.pose.pose.position, M_ENU_NED @ p_ned)
    _set(msg.twist.twist.linear, F_FLU_FRD @ r_ned_frd.T @ v_ned)
    return msg


ROLL_OFFSET_DEG = 2.0
V_OFFSET = np.array([0.24, 0.32, 0.0])           # |.| = 0.4 m/s


def reference_attitude(q_true, world_yaw_deg=0.0):
    """The reference's q_ned_frd: the truth turned 2 deg about north (then about down)."""
    return t3q.qmult(_axangle([0, 0, 1], world_yaw_deg),
                     t3q.qmult(_axangle([1, 0, 0], ROLL_OFFSET_DEG), q_true))


def write_reference(bag_dir, truth_msgs, shift_ns=0, world_yaw_deg=0.0, v_offset=V_OFFSET):
    """/reference/odom = truth turned 2 deg about north (and world_yaw about down),
    velocity + v_offset (NED)."""
    with BagWriter(bag_dir) as bag:
        bag.add_topic('/reference/odom', 'nav_msgs/msg/Odometry')
        for stamp_ns, tm in truth_msgs:
            q = reference_attitude(_wxyz(tm.attitude), world_yaw_deg)
            msg = _odometry(tm.header.stamp, q, _v(tm.velocity) + v_offset, _v(tm.position))
            msg.header.stamp.sec += shift_ns // 10**9
            bag.write('/reference/odom', serialize_message(msg), stamp_ns + shift_ns)
    return bag_dir


@pytest.fixture(scope='module')
def rotated_ref_bag(tmp_path_factory, truth_msgs):
    return write_reference(tmp_path_factory.mktemp('cmp') / 'ref2deg', truth_msgs)


@pytest.fixture(scope='module')
def exact_estimate_bag(tmp_path_factory, truth_msgs):
    """EstimatorState = the truth (attitude and ground velocity), at the truth stamps."""
    out = tmp_path_factory.mktemp('cmp') / 'est'
    with BagWriter(out) as bag:
        bag.add_topic('/uav/estimator/state', 'vaa_msgs/msg/EstimatorState')
        for stamp_ns, tm in truth_msgs:
            est = EstimatorState()
            est.header.stamp = tm.header.stamp
            est.header.frame_id = 'ned'
            est.initialized = True
            est.attitude = tm.attitude
            est.velocity_world = tm.velocity
            bag.write('/uav/estimator/state', serialize_message(est), stamp_ns)
    return out


@pytest.fixture(scope='module')
def replayed_bag(tmp_path_factory, flight_bag):
    out = tmp_path_factory.mktemp('cmp') / 'replayed'
    compare_cmd.run_ours(flight_bag, out, None)
    return out


# --------------------------------------------------------------------------- phases (pure)
def _synthetic_flight(rate=50.0):
    """Ground 0-10 s; climb 10-15 s at 2 m/s; speed-up 15-20 s at 1 m/s^2; cruise 20-30 s at
    5 m/s north; a 0.6 rad/s turn 30-35 s (3 m/s^2); cruise 35-45 s; a roll ramp 45-46 s at
    40 deg/s, held 46-47 s, back 47-48 s; cruise to 50 s; descent 50-55 s at 1 m/s; hover."""
    t = np.arange(0.0, 60.0, 1.0 / rate)
    v = np.zeros((len(t), 3))
    v[(t >= 10) & (t < 15), 2] = -2.0
    speed = np.clip(t - 15.0, 0.0, 5.0) * (t < 50)
    heading = 0.6 * np.clip(t - 30.0, 0.0, 5.0)
    v[:, 0] = speed * np.cos(heading)
    v[:, 1] = speed * np.sin(heading)
    v[(t >= 50) & (t < 55), 2] = 1.0
    p = np.concatenate([[np.zeros(3)], np.cumsum(v[:-1], axis=0) / rate])
    roll = 40.0 * (np.clip(t - 45.0, 0.0, 1.0) - np.clip(t - 47.0, 0.0, 1.0))
    q = np.stack([_axangle([1, 0, 0], r) for r in roll])
    ref = evaluate.Trajectory((T0 + np.round(t * 1e9)).astype(np.int64), p, v, q)
    return t, ref


def test_a_synthetic_flight_is_split_into_ground_climb_cruise_and_manoeuvre():
    t, ref = _synthetic_flight()
    phase = compare.classify_phases(ref)

    def at(seconds):
        return phase[int(np.argmin(np.abs(t - seconds)))]

    assert [at(s) for s in (5.0, 12.0, 17.0, 25.0, 32.5, 40.0, 45.5, 46.5, 47.5, 49.0, 52.0,
                            58.0)] == ['ground', 'climb', 'cruise', 'cruise', 'manoeuvre',
                                       'cruise', 'manoeuvre', 'cruise', 'manoeuvre', 'cruise',
                                       'climb', 'cruise']
    d = compare.durations(ref, compare.scope_masks(ref))
    assert d['ground'] == pytest.approx(10.0, abs=0.05)
    assert d['climb'] == pytest.approx(10.0, abs=0.1)              # 10-15 s and 50-55 s
    assert d['manoeuvre'] == pytest.approx(5.0 + 2.0, abs=0.6)     # the turn and the ramps
    assert d['airborne'] == pytest.approx(d['climb'] + d['cruise'] + d['manoeuvre'])
    assert d['all'] == pytest.approx(60.0, abs=0.05)
    late = compare.scope_masks(ref, start=20.0, end=40.0)
    assert np.count_nonzero(late['all']) == 1000 and not late['ground'].any()


def test_the_reference_before_its_own_large_jumps_is_not_scored():
    import dataclasses
    t, ref = _synthetic_flight()
    jump = lambda s: int(T0 + s * 1e9)          # noqa: E731
    ref = dataclasses.replace(ref, resets=((jump(8.0), 33.0), (jump(17.0), 2.0),
                                           (jump(37.0), 59.0), (jump(43.0), 43.0)))
    ok = compare.trusted(ref)
    # 33 deg at 8 s: [start, 8) out; 2 deg at 17 s: kept; 59 deg at 37 s: back to 17 s out;
    # 43 deg at 43 s: [37, 43) out; after the last jump the reference is the corrected one
    assert not ok[t < 8.0].any() and ok[(t >= 8.0) & (t < 17.0)].all()
    assert not ok[(t >= 17.0) & (t < 43.0)].any() and ok[t >= 43.0].all()
    masks = compare.scope_masks(ref)
    assert np.count_nonzero(masks['all']) == np.count_nonzero(ok)


def test_airborne_is_half_a_metre_above_the_start_or_faster_than_half_a_metre_per_second():
    p = np.array([[5.0, 5.0, -100.0], [5.0, 5.0, -100.4], [0.0, 0.0, -100.6],
                  [0.0, 0.0, -100.0], [0.0, 0.0, -99.0]])
    v = np.array([[0.0, 0.0, 0.0], [0.4, 0.0, 0.0], [0.0, 0.0, 0.0], [0.0, 0.6, 0.0],
                  [0.3, 0.3, 0.3]])
    np.testing.assert_array_equal(compare.airborne(p, v), [False, False, True, True, True])


def test_the_horizontal_acceleration_is_the_mean_over_one_second():
    t = np.arange(0.0, 10.0, 0.01)
    v = np.zeros((len(t), 3))
    v[:, 0] = 2.0 * t                                   # 2 m/s^2 north
    v[:, 2] = 9.0 * t                                   # vertical: ignored
    v[t >= 5.0, 1] = 1.0                                # a 1 m/s step east
    a = compare.horizontal_acceleration(t, v)
    assert a[200] == pytest.approx(2.0, abs=1e-9)
    assert a[500] == pytest.approx(math.hypot(2.0, 1.0), abs=1e-9)   # the step over 1 s
    assert a[0] == pytest.approx(2.0, abs=1e-9)         # the window clipped at the start


def test_the_tilt_rate_of_a_constant_pitch_rate_and_of_a_pure_yaw():
    t = np.arange(0.0, 2.0, 0.005)
    pitch = np.stack([_axangle([0, 1, 0], 35.0 * s) for s in t])
    np.testing.assert_allclose(compare.tilt_rate_deg_s(t, pitch)[10:-10], 35.0, rtol=1e-6)
    yaw = np.stack([_axangle([0, 0, 1], 90.0 * s) for s in t])
    assert np.max(compare.tilt_rate_deg_s(t, yaw)) < 1e-6


def test_the_estimate_is_interpolated_within_20_ms_else_the_nearest_else_not_scored():
    est_ns = T0 + np.array([0, 10, 20, 100, 200], dtype=np.int64) * 1_000_000
    yaw = np.array([0.0, 1.0, 2.0, 10.0, 20.0])         # deg, one per sample
    q = np.stack([_axangle([0, 0, 1], y) for y in yaw])
    v = np.column_stack([yaw, np.zeros(5), np.zeros(5)])
    init = np.array([True, True, True, True, False])
    ref_ns = T0 + np.array([5, 20, 60, 85, 115, 200, 260], dtype=np.int64) * 1_000_000
    s = compare.sample_at(est_ns, q, v, init, ref_ns)
    np.testing.assert_array_equal(s.valid, [True, True, False, True, True, False, False])
    # 5 ms: between 0 and 10 ms (both within 20 ms): interpolated; 85 / 115 ms: only the
    # 100 ms sample is near: that sample as it is; 200 ms: not initialised.
    np.testing.assert_allclose(s.velocity_ned[s.valid, 0], [0.5, 2.0, 10.0, 10.0])
    got = np.degrees(2 * np.arctan2(s.q_ned_frd[s.valid, 3], s.q_ned_frd[s.valid, 0]))
    np.testing.assert_allclose(got, [0.5, 2.0, 10.0, 10.0], atol=1e-9)


def test_scores_of_a_two_degree_roll_offset_and_a_known_velocity_error():
    t, ref = _synthetic_flight()
    q_est = np.stack([t3q.qmult(q, _axangle([1, 0, 0], -2.0)) for q in ref.q_ned_frd])
    v_est = ref.velocity_ned + np.array([0.0, 0.3, 0.4])
    s = compare.sample_at(ref.stamp_ns, q_est, v_est, np.ones(len(t), bool), ref.stamp_ns)
    masks = compare.scope_masks(ref, start=1.0)
    out = compare.scores(ref, s, masks)
    for scope in compare.SCOPES:
        assert out[scope]['samples'] == np.count_nonzero(masks[scope])
        assert out[scope]['tilt_rms_deg'] == pytest.approx(2.0, abs=1e-6)
        assert out[scope]['max_tilt_deg'] == pytest.approx(2.0, abs=1e-6)
        assert out[scope]['velocity_world_rms'] == pytest.approx(0.5, abs=1e-9)
    assert out['ground']['yaw_rms_deg'] == pytest.approx(0.0, abs=1e-6)
    assert np.count_nonzero(masks['all']) == len(t) - 50


# --------------------------------------------------------------------------- reading
def test_load_reference_turns_enu_flu_odometry_into_the_ned_frd_truth(sim_bag):
    truth = evaluate.load_truth(sim_bag)
    ref = evaluate.load_reference(sim_bag, '/sim/truth/odom')
    assert not ref.is_truth and ref.dropped == 0
    np.testing.assert_array_equal(ref.stamp_ns, truth.stamp_ns)
    np.testing.assert_allclose(ref.position_ned, truth.position_ned, atol=1e-9)
    np.testing.assert_allclose(ref.velocity_ned, truth.velocity_ned, atol=1e-9)
    dots = np.abs(np.sum(ref.q_ned_frd * truth.q_ned_frd, axis=1))
    np.testing.assert_allclose(dots, 1.0, atol=1e-12)


def test_load_reference_names_a_missing_topic_and_a_wrong_type(sim_bag):
    with pytest.raises(evaluate.EvaluationError, match='has no topic /reference/odom'):
        evaluate.load_reference(sim_bag)
    with pytest.raises(evaluate.EvaluationError, match='expected nav_msgs/msg/Odometry'):
        evaluate.load_reference(sim_bag, '/sim/truth')


# --------------------------------------------------------------------------- vaa evaluate
def test_vaa_evaluate_reads_two_degrees_of_tilt_against_a_reference_turned_two_degrees(
        exact_estimate_bag, rotated_ref_bag, truth_msgs, capsys):
    args = ['evaluate', str(exact_estimate_bag), '--reference', str(rotated_ref_bag),
            '--start', '0']
    assert cli.main(args) == 0
    out = capsys.readouterr().out
    assert out.splitlines()[0] == "against the autopilot's estimate (reference, not truth)"
    rows = {line.split()[0]: line.split()[1:] for line in out.splitlines()
            if line.startswith('  ')}
    assert rows['tilt_rms_deg'] == ['2.000', '2.000', 'deg']
    assert rows['velocity_world_rms'] == ['0.4000', '0.4000', 'm/s']
    assert cli.main(args + ['--json']) == 0
    values = json.loads(capsys.readouterr().out)
    assert values['against'] == "against the autopilot's estimate (reference, not truth)"
    assert values['reference_is_truth'] is False
    assert values['samples'] == len(truth_msgs)
    for key in ('tilt_rms_deg', 'max_tilt_deg', 'airborne_tilt_rms_deg'):
        assert values[key] == pytest.approx(ROLL_OFFSET_DEG, abs=1e-6)
    assert values['yaw_rms_deg'] < 0.02          # about north, facing north: almost no yaw
    assert values['velocity_world_rms'] == pytest.approx(0.4, abs=1e-9)
    # airborne by this file's own rule on the reference it wrote
    p = np.array([_v(m.position) for _, m in truth_msgs])
    v = np.array([_v(m.velocity) for _, m in truth_msgs]) + V_OFFSET
    up = (p[0, 2] - p[:, 2] > 0.5) | (np.linalg.norm(v, axis=1) > 0.5)
    assert 0 < values['airborne_samples'] == np.count_nonzero(up) < len(truth_msgs)


def test_vaa_evaluate_against_the_truth_as_odometry_equals_the_truth_mode(
        replayed_bag, sim_bag, capsys):
    assert cli.main(['evaluate', str(replayed_bag), '--truth', str(sim_bag), '--json']) == 0
    truth = json.loads(capsys.readouterr().out)
    assert cli.main(['evaluate', str(replayed_bag), '--reference', str(sim_bag),
                     '--reference-topic', '/sim/truth/odom', '--json']) == 0
    ref = json.loads(capsys.readouterr().out)
    assert ref['samples'] == truth['samples'] == 400
    for key in ('yaw_rms_deg', 'max_yaw_deg', 'velocity_world_rms'):
        assert ref[key] == pytest.approx(truth[key], rel=1e-6, abs=1e-9)
    # the tilt against a reference: between the gravity directions in body axes
    est = evaluate.load_estimates(replayed_bag)
    true = evaluate.load_truth(sim_bag)
    keep = (true.stamp_ns - true.stamp_ns[0]) * 1e-9 >= 10.0
    g_est = np.array([t3q.quat2mat(q).T[:, 2] for q in est.q_ned_frd[keep]])
    g_true = np.array([t3q.quat2mat(q).T[:, 2] for q in true.q_ned_frd[keep]])
    tilt = np.degrees(np.arccos(np.clip(np.sum(g_est * g_true, axis=1), -1.0, 1.0)))
    assert ref['tilt_rms_deg'] == pytest.approx(np.sqrt(np.mean(tilt ** 2)), rel=1e-5)
    assert ref['tilt_rms_deg'] == pytest.approx(truth['tilt_rms_deg'], abs=0.005)
    assert 0.0 < ref['tilt_rms_deg'] < 0.5


def test_vaa_evaluate_runs_the_baselines_against_a_reference_with_and_without_the_mag(
        flight_bag, capsys):
    base = ['evaluate', '--reference', str(flight_bag), '--json', '--start', '2']
    assert cli.main(['evaluate', '--baseline', 'mahony', '--truth', str(flight_bag)]) == 1
    capsys.readouterr()
    assert cli.main(base + ['--baseline', 'mahony']) == 0
    marg = json.loads(capsys.readouterr().out)
    assert 'declination +12.48 deg' in marg['estimate']      # the log's parameter
    assert 0.0 < marg['tilt_rms_deg'] < 1.0 and 1.0 < marg['yaw_rms_deg'] < 6.0
    assert marg['velocity_world_rms'] is None and marg['us_per_update'] > 0
    assert cli.main(base + ['--baseline', 'madgwick', '--no-mag']) == 0
    imu = json.loads(capsys.readouterr().out)
    assert 'no magnetometer' in imu['estimate']
    assert 0.0 < imu['tilt_rms_deg'] < 1.0 and imu['yaw_rms_deg'] is None


def test_vaa_evaluate_names_a_missing_reference_topic_in_one_line(
        exact_estimate_bag, sim_bag, capsys):
    assert cli.main(['evaluate', str(exact_estimate_bag), '--reference', str(sim_bag)]) == 1
    err = capsys.readouterr().err
    assert err.count('\n') == 1 and err.startswith('vaa evaluate: error:')
    assert 'has no topic /reference/odom' in err


def test_vaa_evaluate_refuses_a_reference_that_does_not_overlap_the_estimate(
        tmp_path, exact_estimate_bag, truth_msgs, capsys):
    later = write_reference(tmp_path / 'later', truth_msgs, shift_ns=1000 * 10**9)
    assert cli.main(['evaluate', str(exact_estimate_bag), '--reference', str(later),
                     '--start', '0']) == 1
    err = capsys.readouterr().err
    assert err.count('\n') == 1 and 'do not overlap in time' in err
    assert cli.main(['evaluate', str(exact_estimate_bag), '--reference', str(later),
                     '--start', '50']) == 1
    assert 'the reference has no sample in [50, end)' in capsys.readouterr().err


def test_vaa_evaluate_refuses_no_mag_without_a_baseline(exact_estimate_bag, capsys):
    assert cli.main(['evaluate', str(exact_estimate_bag), '--reference',
                     str(exact_estimate_bag), '--no-mag']) == 2
    assert '--no-mag applies to --baseline only' in capsys.readouterr().err


# --------------------------------------------------------------------------- vaa compare
@pytest.fixture(scope='module')
def compared(flight_bag, sim_bag):
    """(flight against the reference, the same flight against the truth)."""
    return (compare_cmd.compare_bag(flight_bag, None, 0.0, None),
            compare_cmd.compare_bag(sim_bag, None, 0.0, None))


def test_vaa_compare_scores_every_estimator_and_phase_alike_against_truth_as_a_reference(
        compared):
    against_ref, against_truth = compared
    assert not against_ref['reference_is_truth'] and against_truth['reference_is_truth']
    assert against_ref['against'].startswith('reference (autopilot estimate, not truth)')
    assert against_truth['against'].startswith('truth (simulator')
    assert [e['key'] for e in against_ref['estimators']] == [
        'ours', 'mahony', 'mahony_no_mag', 'madgwick', 'madgwick_no_mag']
    assert against_ref['declination_deg'] == pytest.approx(against_truth['declination_deg'])
    for a, b in zip(against_ref['estimators'], against_truth['estimators'], strict=True):
        assert a['error'] is None and b['error'] is None, (a['error'], b['error'])
        for scope in compare.SCOPES:
            for key in compare.SCORE_KEYS:
                x, y = a['scores'][scope][key], b['scores'][scope][key]
                assert (math.isnan(x) and math.isnan(y)) or x == pytest.approx(
                    y, rel=1e-6, abs=1e-9), (a['key'], scope, key, x, y)
    ours = against_ref['estimators'][0]['scores']
    assert ours['airborne']['samples'] > 0 and ours['ground']['samples'] > 0
    assert 0.0 < ours['airborne']['tilt_rms_deg'] < 0.5
    assert 0.0 < ours['airborne']['velocity_world_rms'] < 0.1
    d = against_ref['durations_s']
    assert d['ground'] + d['airborne'] == pytest.approx(d['all'])
    assert d['ground'] == pytest.approx(1.4, abs=0.5)           # the take-off is at 1 s
    for row in against_ref['estimators'][1:]:
        assert math.isnan(row['scores']['airborne']['velocity_world_rms'])
        assert math.isnan(row['scores']['airborne']['yaw_rms_deg']) == row['key'].endswith(
            'no_mag')


def test_vaa_compare_prints_the_table_labels_the_reference_and_writes_markdown(
        flight_bag, tmp_path, capsys):
    assert cli.main(['compare', str(flight_bag), '--start', '0', '-o', str(tmp_path)]) == 0
    out = capsys.readouterr().out
    assert 'reference (autopilot estimate, not truth)' in out
    assert "the autopilot's own estimate, not truth" in out
    lines = out.splitlines()
    header = next(line for line in lines if line.startswith('estimator'))
    assert header.count('tilt') == header.count('yaw') == header.count(' v') == 5
    rows = {line.split('|')[0].strip(): [c.split() for c in line.split('|')[1:]]
            for line in lines if '|' in line}
    assert set(compare_cmd.TABLE_SCOPES) <= set(' '.join(lines).split())
    ours = rows['ours (av_estimator)']
    assert len(ours) == 5 and all(len(group) == 3 for group in ours)
    assert float(ours[0][0]) < 0.5 and ours[0][2] != '-'            # airborne tilt, v
    assert rows['Mahony IMU only'][0][1] == '-'                     # no heading: yaw not scored
    assert rows['Mahony MARG'][0][2] == '-'                         # no velocity
    md = (tmp_path / f'compare_{flight_bag.name}.md').read_text(encoding='utf-8')
    assert md.startswith('# vaa compare') and 'reference (autopilot estimate, not truth)' in md
    table = [line for line in md.splitlines() if line.startswith('|')]
    assert len(table) == 2 + 5 and all(line.count('|') == 17 for line in table)


def test_vaa_compare_json_is_one_object_and_says_truth_for_a_sim_bag(sim_bag, capsys):
    assert cli.main(['compare', str(sim_bag), '--json', '--start', '2', '--end', '12']) == 0
    out = capsys.readouterr().out
    assert len(out.strip().splitlines()) == 1
    flight = json.loads(out)
    assert flight['reference_is_truth'] is True and 'truth' in flight['against']
    assert 'not truth' not in flight['against']
    assert flight['interval'] == {'start_s': 2.0, 'end_s': 12.0}
    ours = flight['estimators'][0]
    assert set(ours['scores']) == set(compare.SCOPES)
    assert ours['scores']['manoeuvre']['tilt_rms_deg'] is None      # a hover: no manoeuvre
    assert ours['scores']['airborne']['samples'] == 2000


def test_vaa_compare_refuses_a_bag_without_reference_or_truth_and_an_empty_interval(
        exact_estimate_bag, flight_bag, capsys):
    assert cli.main(['compare', str(exact_estimate_bag)]) == 1
    err = capsys.readouterr().err
    assert err.count('\n') == 1 and 'neither /reference/odom' in err
    assert cli.main(['compare', str(flight_bag), '--start', '30']) == 1
    assert 'no sample in [30, end)' in capsys.readouterr().err
    assert cli.main(['compare', str(flight_bag), '--start', '5', '--end', '4']) == 2


# --------------------------------------------------------------------------- plot, report
def test_the_attitude_and_velocity_figures_draw_the_reference_dashed(
        replayed_bag, tmp_path, truth_msgs):
    # heading 90 deg off and 1 m/s north: the body velocity differs from the NED one
    offset = np.array([1.0, 0.0, 0.0])
    ref_bag = write_reference(tmp_path / 'turned', truth_msgs, world_yaw_deg=90.0,
                              v_offset=offset)
    flight = plot.load_flight(replayed_bag, ref_bag)
    assert flight.has(plot.REFERENCE) and not flight.has(plot.TRUTH)
    figures, skipped = plot.draw_all(flight, {'fig7_attitude', 'fig8_velocity'})
    assert skipped == {}
    truth_t = np.array([s for s, _ in truth_msgs]) * 1e-9 - flight.t0
    euler = np.degrees([te.quat2euler(reference_attitude(_wxyz(m.attitude), 90.0), 'rzyx')
                        for _, m in truth_msgs])                 # (yaw, pitch, roll)
    lines = {ln.get_label(): ln for ax in figures['fig7_attitude'].axes for ln in ax.lines}
    for name, k in (('roll', 2), ('pitch', 1), ('yaw', 0)):
        line = lines[f'{name} autopilot estimate (reference)']
        assert line.get_linestyle() == '--'
        np.testing.assert_allclose(line.get_xdata(), truth_t, atol=1e-6)
        np.testing.assert_allclose(line.get_ydata(), euler[:, k], atol=1e-6)
    title = figures['fig7_attitude']._suptitle.get_text()
    assert 'against autopilot estimate (reference)' in title
    lines = {ln.get_label(): ln for ax in figures['fig8_velocity'].axes for ln in ax.lines}
    v_truth = np.array([_v(m.velocity) for _, m in truth_msgs]) + offset
    for k, axis in enumerate('NED'):
        line = lines[f'v_{axis} autopilot estimate (reference)']
        assert line.get_linestyle() == '--'
        np.testing.assert_allclose(line.get_ydata(), v_truth[:, k], atol=1e-9)
    assert 'v_E mocap (40 Hz)' in lines


def test_the_report_has_the_table_against_the_reference_not_truth(replayed_bag, flight_bag):
    page, _ = report.build_report(replayed_bag, flight_bag, dpi=20)
    assert 'reference, not truth' in page and 'vaa evaluate --reference' in page
    assert 'Estimate against truth' not in page
