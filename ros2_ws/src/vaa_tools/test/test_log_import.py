"""vaa import turns PX4 ULog and ArduPilot DataFlash logs into bags with REP 103 frames.

The logs are written here from a simulated flight with known values
(log_fixtures: level, yawing at a constant rate, constant NED velocity);
pyulog / pymavlink read them, and the bags are read back with the
independent ``rosbags`` library.
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest
import yaml
from log_fixtures import TRUTH, G, ardupilot_33_bin, ardupilot_bin, px4_ulog
from rosbags.highlevel import AnyReader

from vaa_common.frames import q_enu_flu_to_q_ned_frd
from vaa_tools import cli
from vaa_tools.log_import import flight_log
from vaa_tools.log_import.dataflash import quaternion_of_euler, read_dataflash
from vaa_tools.log_import.ulog import read_ulog


def read_bag(bag: Path) -> dict[str, list[tuple[int, object]]]:
    """topic -> [(log time ns, message)] in stored order, read with rosbags."""
    out: dict[str, list[tuple[int, object]]] = {}
    with AnyReader([bag]) as reader:
        for conn, t, raw in reader.messages():
            out.setdefault(conn.topic, []).append((t, reader.deserialize(raw, conn.msgtype)))
    return out


def stamp(msg) -> float:
    return msg.header.stamp.sec + msg.header.stamp.nanosec * 1e-9


def custom(bag: Path) -> dict[str, str]:
    meta = yaml.safe_load((bag / 'metadata.yaml').read_text())
    return meta['rosbag2_bagfile_information']['custom_data']


def run_import(kind: str, log: Path, bag: Path, *extra: str) -> int:
    return cli.main(['import', kind, str(log), '-o', str(bag), *extra])


def vec(v) -> np.ndarray:
    return np.array([v.x, v.y, v.z])


@pytest.fixture(scope='module', params=['v1.13', 'v1.14'])
def px4(request, tmp_path_factory):
    """(variant, bag) of the PX4 flight: v1.13 with battery current, v1.14 with ESC telemetry."""
    root = tmp_path_factory.mktemp(f'px4_{request.param}')
    log = px4_ulog(root / 'flight.ulg', variant=request.param, mocap=True,
                   esc='esc' if request.param == 'v1.14' else 'battery')
    assert run_import('ulog', log, root / 'bag') == 0
    return request.param, root / 'bag', read_bag(root / 'bag')


@pytest.fixture(scope='module')
def ardupilot(tmp_path_factory):
    root = tmp_path_factory.mktemp('ardupilot')
    log = ardupilot_bin(root / 'flight.bin')
    assert run_import('dataflash', log, root / 'bag') == 0
    return root / 'bag', read_bag(root / 'bag')


# --- PX4: frames, units, stamps -----------------------------------------------------------------

def test_a_level_px4_vehicle_reads_plus_g_on_flu_z_and_its_yaw_rate_negated(px4):
    _, _, msgs = px4
    imu = [m for _, m in msgs['/uav/imu']]
    assert len(imu) == 1000
    assert imu[0].header.frame_id == 'base_link'
    accel = np.array([vec(m.linear_acceleration) for m in imu])
    gyro = np.array([vec(m.angular_velocity) for m in imu])
    np.testing.assert_allclose(accel, np.tile([0.0, 0.0, G], (len(imu), 1)), atol=1e-5)
    np.testing.assert_allclose(gyro, np.tile([0.0, 0.0, -TRUTH.yaw_rate], (len(imu), 1)),
                               atol=1e-6)
    assert all(m.orientation_covariance[0] == -1.0 for m in imu)


def test_px4_gauss_become_tesla_in_flu(px4):
    _, _, msgs = px4
    mag = [m for _, m in msgs['/uav/mag']]
    t = np.array([stamp(m) for m in mag])
    field = np.array([vec(m.magnetic_field) for m in mag])
    expected_frd = TRUTH.mag_frd_gauss(t) * 1e-4
    np.testing.assert_allclose(field, expected_frd * [1.0, -1.0, -1.0], atol=1e-9)
    assert np.linalg.norm(field[0]) == pytest.approx(
        np.linalg.norm(TRUTH.mag_ned_gauss) * 1e-4, rel=1e-6)


def test_px4_north_velocity_becomes_enu_y_with_the_speed_accuracy_squared(px4):
    _, _, msgs = px4
    vel = [m for _, m in msgs['/uav/gps/velocity']]
    assert len(vel) == 20 and vel[0].header.frame_id == 'map'
    vn, ve, vd = TRUTH.v_ned
    for m in vel:
        np.testing.assert_allclose(vec(m.twist.twist.linear), [ve, vn, -vd], atol=1e-6)
        assert [m.twist.covariance[i] for i in (0, 7, 14)] == pytest.approx([0.09] * 3)


def test_px4_fix_has_degrees_metres_and_the_eph_epv_covariance(px4):
    variant, _, msgs = px4
    fixes = [m for _, m in msgs['/uav/gps/fix']]
    t = np.array([stamp(m) for m in fixes])
    lat, lon = TRUTH.lat_lon(t)
    alt = TRUTH.alt0 - TRUTH.position_ned(t)[:, 2]
    tolerance = 1e-7 if variant == 'v1.13' else 1e-12       # 1e-7 deg integers, or float64
    np.testing.assert_allclose([m.latitude for m in fixes], lat, rtol=0, atol=tolerance)
    np.testing.assert_allclose([m.longitude for m in fixes], lon, rtol=0, atol=tolerance)
    np.testing.assert_allclose([m.altitude for m in fixes], alt, rtol=0, atol=1e-3)
    assert all(m.status.status == 0 for m in fixes)
    cov = fixes[0].position_covariance
    assert [cov[0], cov[4], cov[8]] == pytest.approx([1.44, 1.44, 3.24])
    assert fixes[0].position_covariance_type == 2


def test_px4_reference_quaternion_round_trips_and_its_yaw_follows_rep_103(px4):
    _, _, msgs = px4
    odom = [m for _, m in msgs['/reference/odom']]
    t = np.array([stamp(m) for m in odom])
    expected = TRUTH.q_ned_frd(t)
    for m, q in zip(odom, expected, strict=True):
        o = m.pose.pose.orientation
        back = q_enu_flu_to_q_ned_frd([o.w, o.x, o.y, o.z])
        assert abs(float(np.dot(back, q))) == pytest.approx(1.0, abs=1e-6)
        yaw_enu = math.atan2(2 * (o.w * o.z + o.x * o.y), 1 - 2 * (o.y ** 2 + o.z ** 2))
        psi = TRUTH.yaw(np.array([stamp(m)]))[0]
        assert math.remainder(yaw_enu - (math.pi / 2 - psi), 2 * math.pi) == pytest.approx(
            0.0, abs=1e-5)
    assert odom[0].header.frame_id == 'map' and odom[0].child_frame_id == 'base_link'


def test_px4_reference_position_is_enu_and_its_twist_the_ground_velocity_in_flu(px4):
    _, _, msgs = px4
    for _, m in msgs['/reference/odom'][::37]:
        t = np.array([stamp(m)])
        n, e, d = TRUTH.position_ned(t)[0]
        np.testing.assert_allclose(vec(m.pose.pose.position), [e, n, -d], atol=1e-4)
        psi = TRUTH.yaw(t)[0]
        vn, ve, vd = TRUTH.v_ned
        v_frd = [vn * math.cos(psi) + ve * math.sin(psi), -vn * math.sin(psi) + ve * math.cos(psi),
                 vd]
        np.testing.assert_allclose(vec(m.twist.twist.linear), [v_frd[0], -v_frd[1], -v_frd[2]],
                                   atol=1e-5)
        np.testing.assert_allclose(vec(m.twist.twist.angular), [0.0, 0.0, -TRUTH.yaw_rate],
                                   atol=1e-6)


def test_px4_mocap_pose_is_in_enu(px4):
    _, _, msgs = px4
    poses = [m for _, m in msgs['/uav/mocap/pose']]
    assert len(poses) == 200
    for m in poses[::50]:
        n, e, d = TRUTH.position_ned(np.array([stamp(m)]))[0]
        np.testing.assert_allclose(vec(m.pose.position), [e, n, -d], atol=1e-4)


def test_px4_stamps_are_the_sample_times_and_messages_are_logged_at_them(px4):
    variant, _, msgs = px4
    imu_t = np.array([stamp(m) for _, m in msgs['/uav/imu']])
    np.testing.assert_allclose(imu_t, TRUTH.times(250.0, 4.0), atol=1e-9)
    mag_t = np.array([stamp(m) for _, m in msgs['/uav/mag']])
    np.testing.assert_allclose(mag_t, TRUTH.times(50.0, 4.0), atol=1e-9)  # timestamp_sample
    gps_t = np.array([stamp(m) for _, m in msgs['/uav/gps/fix']])
    np.testing.assert_allclose(gps_t, TRUTH.times(5.0, 4.0), atol=1e-9)   # v1.14: the sample
    for topic in msgs:
        for log_ns, m in msgs[topic]:
            assert log_ns == m.header.stamp.sec * 1_000_000_000 + m.header.stamp.nanosec


def test_px4_esc_currents_or_the_battery_current_quartered(px4):
    variant, bag, msgs = px4
    esc = [m for _, m in msgs['/uav/esc']]
    if variant == 'v1.14':
        assert list(esc[3].current) == pytest.approx([1.0, 2.0, 3.0, 4.0])
        assert list(esc[3].rpm) == pytest.approx([5000, 5100, 5200, 5300])
        assert custom(bag)['vaa.import.esc_source'] == 'esc'
    else:
        assert list(esc[3].current) == pytest.approx([2.0] * 4)
        assert esc[3].voltage == pytest.approx(16.1)
        assert custom(bag)['vaa.import.esc_source'] == 'battery'


def test_px4_custom_data_names_the_log_and_holds_the_gps_delay_and_the_used_declination(px4):
    variant, bag, _ = px4
    data = custom(bag)
    assert data['vaa.import.source'] == 'flight.ulg'
    assert data['vaa.import.autopilot'] == 'px4'
    assert data['vaa.import.firmware'].startswith('PX4 v1.1')
    assert data['vaa.import.hardware'] == 'PX4_FMU_V5'
    assert float(data['vaa.import.gps_delay_s']) == pytest.approx(0.11)
    assert float(data['vaa.import.mag_declination_rad']) == pytest.approx(math.radians(2.5))
    assert float(data['vaa.import.utc_start_s']) == pytest.approx(
        TRUTH.utc_at_boot_s + TRUTH.t_start, abs=1e-3)
    assert 'vaa.import.window' not in data


def test_the_px4_declination_is_left_out_when_ekf2_took_it_from_the_world_model(tmp_path):
    log = px4_ulog(tmp_path / 'f.ulg', decl_type=1, duration=1.0)
    assert run_import('ulog', log, tmp_path / 'bag') == 0
    assert 'vaa.import.mag_declination_rad' not in custom(tmp_path / 'bag')


def test_the_magnetometer_ekf2_fused_is_imported_when_two_are_logged(tmp_path):
    log = px4_ulog(tmp_path / 'two.ulg', second_mag=True)
    assert run_import('ulog', log, tmp_path / 'bag') == 0
    msgs = read_bag(tmp_path / 'bag')
    first = msgs['/uav/mag'][0][1].magnetic_field
    t0 = stamp(msgs['/uav/mag'][0][1])
    expected = TRUTH.mag_frd_gauss(np.array([t0]))[0] * 1e-4     # the untouched field, FRD
    assert np.allclose(vec(first), expected * np.array([1.0, -1.0, -1.0]), atol=1e-9)


def test_accelerometer_samples_px4_flagged_as_clipped_are_reported(tmp_path, capsys):
    log = px4_ulog(tmp_path / 'clip.ulg', clipped=7)
    assert run_import('ulog', log, tmp_path / 'bag') == 0
    err = capsys.readouterr().err
    assert 'IMU clipping: PX4 flagged 7 accelerometer samples' in err and 'z 7' in err


def test_the_references_own_jumps_go_into_the_metadata(tmp_path):
    log = px4_ulog(tmp_path / 'reset.ulg', attitude_reset=(2.0, 40.0))
    assert run_import('ulog', log, tmp_path / 'bag') == 0
    t, deg = custom(tmp_path / 'bag')['vaa.import.reference_resets'].split(':')
    assert float(deg) == pytest.approx(40.0, abs=0.1)
    assert float(t) == pytest.approx(TRUTH.t_start + 2.0, abs=0.02)


def test_the_window_keeps_only_the_samples_between_start_and_end(tmp_path):
    log = px4_ulog(tmp_path / 'f.ulg')
    assert run_import('ulog', log, tmp_path / 'bag', '--start', '1', '--end', '2.5') == 0
    msgs = read_bag(tmp_path / 'bag')
    t0 = TRUTH.t_start
    for topic, items in msgs.items():
        t = np.array([stamp(m) for _, m in items])
        assert t.min() >= t0 + 1.0 - 1e-9 and t.max() <= t0 + 2.5 + 1e-9, topic
    assert len(msgs['/uav/imu']) == 376          # 1.0 s to 2.5 s at 250 Hz, both ends kept
    assert custom(tmp_path / 'bag')['vaa.import.window'] == '1,2.5'


def test_a_window_past_the_imu_is_refused_with_one_line(tmp_path, capsys):
    log = px4_ulog(tmp_path / 'f.ulg', duration=1.0)
    assert run_import('ulog', log, tmp_path / 'bag', '--start', '5') == 1
    err = capsys.readouterr().err.strip()
    assert err.startswith('vaa import: error: no IMU sample between 5 s') and '\n' not in err


def test_sensor_gyro_and_accel_replace_a_sensor_combined_logged_much_slower(tmp_path):
    log = px4_ulog(tmp_path / 'f.ulg', imu_hz=100.0, raw_imu_hz=800.0, duration=1.0)
    imported = read_ulog(log)
    assert imported.imu.source == 'sensor_gyro/sensor_accel[0]'
    assert flight_log.rate_hz(imported.imu.t_s) == pytest.approx(800.0)
    np.testing.assert_allclose(imported.imu.accel_frd[:, 2], -G, atol=1e-5)


def test_a_px4_log_without_gps_imports_with_a_warning(tmp_path, capsys):
    log = px4_ulog(tmp_path / 'f.ulg', gps_hz=None, duration=1.0)
    assert run_import('ulog', log, tmp_path / 'bag') == 0
    assert 'vaa import: warning: no GPS: the replay will be attitude-only' in (
        capsys.readouterr().err)
    assert '/uav/gps/velocity' not in read_bag(tmp_path / 'bag')


def test_a_velocity_flag_never_set_by_an_old_px4_sitl_does_not_drop_the_velocity(tmp_path,
                                                                                 capsys):
    log = px4_ulog(tmp_path / 'f.ulg', gps_velocity_valid=0, duration=1.0)
    assert run_import('ulog', log, tmp_path / 'bag') == 0
    assert 'vel_ned_valid is never set' in capsys.readouterr().err
    assert len(read_bag(tmp_path / 'bag')['/uav/gps/velocity']) == 5


def test_a_gps_logged_too_slowly_is_skipped_with_a_warning_naming_its_rate(tmp_path, capsys):
    log = px4_ulog(tmp_path / 'f.ulg', gps_hz=0.5, duration=6.0)
    assert run_import('ulog', log, tmp_path / 'bag') == 0
    err = capsys.readouterr().err
    assert 'gps (vehicle_gps_position) logged at 0.50 Hz, below 1 Hz: skipped' in err
    assert '/uav/gps/fix' not in read_bag(tmp_path / 'bag')


def test_the_summary_is_ros2_bag_info_of_the_result(tmp_path, capsys):
    log = px4_ulog(tmp_path / 'f.ulg', duration=1.0)
    assert run_import('ulog', log, tmp_path / 'bag') == 0
    out = capsys.readouterr().out
    assert 'Storage id:        mcap' in out
    assert 'Topic: /uav/imu | Type: sensor_msgs/msg/Imu | Count: 250 |' in out


# --- PX4: errors -------------------------------------------------------------------------------

def one_error(capsys) -> str:
    err = capsys.readouterr().err.strip()
    assert err.startswith('vaa import: error: ') and '\n' not in err, err
    return err


def test_a_ulog_truncated_in_its_header_is_refused_with_one_line(tmp_path, capsys):
    log = tmp_path / 'cut.ulg'
    log.write_bytes(px4_ulog(tmp_path / 'f.ulg').read_bytes()[:10])
    assert run_import('ulog', log, tmp_path / 'bag') == 1
    assert 'truncated ULog (10 bytes' in one_error(capsys)
    assert not (tmp_path / 'bag').exists()


def test_a_ulog_truncated_before_its_data_is_refused_with_one_line(tmp_path, capsys):
    log = tmp_path / 'cut.ulg'
    log.write_bytes(px4_ulog(tmp_path / 'f.ulg').read_bytes()[:900])
    assert run_import('ulog', log, tmp_path / 'bag') == 1
    assert 'truncated before its data section' in one_error(capsys)


def test_a_ulog_cut_in_flight_imports_what_it_holds(tmp_path):
    whole = px4_ulog(tmp_path / 'f.ulg').read_bytes()
    log = tmp_path / 'cut.ulg'
    log.write_bytes(whole[:len(whole) * 3 // 4 + 7])
    imported = read_ulog(log)
    assert 0 < len(imported.imu) <= 1000


def test_random_bytes_are_not_a_ulog(tmp_path, capsys):
    log = tmp_path / 'noise.ulg'
    log.write_bytes(np.random.default_rng(1).bytes(4096))
    assert run_import('ulog', log, tmp_path / 'bag') == 1
    assert 'not a ULog file' in one_error(capsys)


def test_a_dataflash_log_is_not_a_ulog(tmp_path, capsys):
    log = ardupilot_bin(tmp_path / 'f.bin', duration=0.5)
    assert run_import('ulog', log, tmp_path / 'bag') == 1
    assert 'not a ULog file' in one_error(capsys)


def test_a_ulog_without_imu_is_refused_with_one_line(tmp_path, capsys):
    log = px4_ulog(tmp_path / 'f.ulg', imu=False)
    assert run_import('ulog', log, tmp_path / 'bag') == 1
    assert 'no IMU: the log has neither sensor_combined' in one_error(capsys)


def test_a_ulog_with_a_slow_imu_is_refused_naming_its_rate(tmp_path, capsys):
    log = px4_ulog(tmp_path / 'f.ulg', imu_hz=20.0)
    assert run_import('ulog', log, tmp_path / 'bag') == 1
    assert 'the IMU (sensor_combined) is logged at 20.0 Hz, below the 50 Hz' in one_error(capsys)


def test_an_existing_output_is_refused_and_left_alone(tmp_path, capsys):
    log = px4_ulog(tmp_path / 'f.ulg', duration=1.0)
    (tmp_path / 'bag').mkdir()
    (tmp_path / 'bag' / 'keep').write_text('x')
    assert run_import('ulog', log, tmp_path / 'bag') == 1
    assert 'already exists' in one_error(capsys)
    assert [p.name for p in (tmp_path / 'bag').iterdir()] == ['keep']


# --- ArduPilot ---------------------------------------------------------------------------------

def test_a_level_ardupilot_vehicle_reads_plus_g_on_flu_z_from_imu_instance_0(ardupilot):
    _, msgs = ardupilot
    imu = [m for _, m in msgs['/uav/imu']]
    assert len(imu) == 1600                  # instance 1 (all 9.0) left out
    accel = np.array([vec(m.linear_acceleration) for m in imu])
    gyro = np.array([vec(m.angular_velocity) for m in imu])
    np.testing.assert_allclose(accel, np.tile([0.0, 0.0, G], (len(imu), 1)), atol=1e-5)
    np.testing.assert_allclose(gyro, np.tile([0.0, 0.0, -TRUTH.yaw_rate], (len(imu), 1)),
                               atol=1e-6)
    np.testing.assert_allclose([stamp(m) for m in imu], TRUTH.times(400.0, 4.0), atol=1e-9)


def test_ardupilot_milligauss_become_tesla_in_flu(ardupilot):
    _, msgs = ardupilot
    mag = [m for _, m in msgs['/uav/mag']]
    t = np.array([stamp(m) for m in mag])
    expected_mg = np.round(TRUTH.mag_frd_gauss(t) * 1000.0)
    field = np.array([vec(m.magnetic_field) for m in mag])
    np.testing.assert_allclose(field, expected_mg * 1e-7 * [1.0, -1.0, -1.0], atol=1e-12)


def test_ardupilot_speed_and_course_give_the_enu_velocity_with_gpa_accuracy(ardupilot):
    _, msgs = ardupilot
    vel = [m for _, m in msgs['/uav/gps/velocity']]
    assert len(vel) == 20
    vn, ve, vd = TRUTH.v_ned
    for m in vel:
        np.testing.assert_allclose(vec(m.twist.twist.linear), [ve, vn, -vd], atol=1e-5)
        assert m.twist.covariance[0] == pytest.approx(0.09)
    fix = msgs['/uav/gps/fix'][0][1]
    lat, lon = TRUTH.lat_lon(np.array([stamp(fix)]))
    assert (fix.latitude, fix.longitude) == pytest.approx((lat[0], lon[0]), abs=1e-7)
    assert fix.altitude == pytest.approx(TRUTH.alt0 - TRUTH.p0_ned[2], abs=0.01)
    assert fix.position_covariance[0] == pytest.approx(1.44)
    assert fix.position_covariance[8] == pytest.approx(3.24)


def test_ardupilot_att_and_xkf1_make_the_reference_in_rep_103(ardupilot):
    _, msgs = ardupilot
    odom = [m for _, m in msgs['/reference/odom']]
    assert len(odom) == 200
    for m in odom[::23]:
        t = np.array([stamp(m)])
        o = m.pose.pose.orientation
        back = q_enu_flu_to_q_ned_frd([o.w, o.x, o.y, o.z])
        assert abs(float(np.dot(back, TRUTH.q_ned_frd(t)[0]))) == pytest.approx(1.0, abs=1e-8)
        n, e, d = TRUTH.position_ned(t)[0]
        np.testing.assert_allclose(vec(m.pose.pose.position), [e, n, -d], atol=0.05)
        assert m.twist.twist.angular.z == pytest.approx(-TRUTH.yaw_rate, abs=1e-6)


def test_ardupilot_esc_currents_by_instance_and_the_parameters(ardupilot):
    bag, msgs = ardupilot
    esc = msgs['/uav/esc'][5][1]
    assert list(esc.current) == pytest.approx([1.0, 2.0, 3.0, 4.0])
    data = custom(bag)
    assert data['vaa.import.autopilot'] == 'ardupilot'
    assert data['vaa.import.firmware'] == 'ArduCopter V4.5.7 (2a3dc4b7)'
    assert data['vaa.import.hardware'] == 'CubeOrange'
    assert float(data['vaa.import.gps_delay_s']) == pytest.approx(0.22)
    assert 'vaa.import.mag_declination_rad' not in data      # COMPASS_DEC 0 with AUTODEC
    assert float(data['vaa.import.utc_start_s']) == pytest.approx(
        TRUTH.utc_at_boot_s + TRUTH.t_start, abs=1e-3)


def test_ardupilot_battery_current_is_quartered_without_esc_telemetry(tmp_path):
    log = ardupilot_bin(tmp_path / 'f.bin', esc='battery', duration=1.0)
    imported = read_dataflash(log)
    assert imported.esc is not None and imported.esc.kind == 'battery'
    np.testing.assert_allclose(imported.esc.current_a, 2.0)


def test_a_50_hz_imu_whose_stamps_jitter_is_still_50_hz(tmp_path):
    log = ardupilot_bin(tmp_path / 'f.bin', imu_hz=50.0, imu_jitter_s=0.002, duration=4.0)
    assert run_import('dataflash', log, tmp_path / 'bag') == 0
    assert len(read_bag(tmp_path / 'bag')['/uav/imu']) == 200


def test_a_compass_that_reads_0_throughout_is_skipped_with_a_warning(tmp_path, capsys):
    log = ardupilot_bin(tmp_path / 'f.bin', compass=False, duration=1.0)
    assert run_import('dataflash', log, tmp_path / 'bag') == 0
    assert 'mag (MAG[0]) reads 0 throughout (no compass): skipped' in capsys.readouterr().err
    assert '/uav/mag' not in read_bag(tmp_path / 'bag')


def test_an_arducopter_3_3_log_stamped_in_milliseconds_imports(tmp_path):
    imported = read_dataflash(ardupilot_33_bin(tmp_path / 'old.bin'))
    np.testing.assert_allclose(imported.imu.t_s, TRUTH.times(50.0, 4.0), atol=1e-9)
    assert imported.gps is not None
    np.testing.assert_allclose(imported.gps.t_s, TRUTH.times(5.0, 4.0), atol=1e-9)  # T, not tow
    np.testing.assert_allclose(imported.gps.v_ned, np.tile(TRUTH.v_ned, (20, 1)), atol=0.01)
    assert imported.reference is not None and imported.reference.source == 'ATT+EKF1'
    assert imported.esc is not None
    np.testing.assert_allclose(imported.esc.current_a, 2.0)          # 800 x 10 mA / 4
    assert imported.mag_declination_rad == pytest.approx(0.05)


def test_euler_angles_become_the_quaternion_of_rz_ry_rx():
    from transforms3d.euler import euler2quat

    roll, pitch, yaw = np.array([0.3, -1.2]), np.array([-0.4, 0.7]), np.array([2.9, -0.1])
    q = quaternion_of_euler(roll, pitch, yaw)
    for i in range(2):
        np.testing.assert_allclose(q[i], euler2quat(yaw[i], pitch[i], roll[i], 'rzyx'),
                                   atol=1e-12)


def test_random_bytes_are_not_a_dataflash_log(tmp_path, capsys):
    log = tmp_path / 'noise.bin'
    log.write_bytes(np.random.default_rng(2).bytes(4096))
    assert run_import('dataflash', log, tmp_path / 'bag') == 1
    assert 'not an ArduPilot DataFlash log' in one_error(capsys)


def test_a_dataflash_log_truncated_in_its_definitions_is_refused(tmp_path, capsys):
    log = tmp_path / 'cut.bin'
    log.write_bytes(ardupilot_bin(tmp_path / 'f.bin').read_bytes()[:600])
    assert run_import('dataflash', log, tmp_path / 'bag') == 1
    assert 'truncated DataFlash log' in one_error(capsys)


def test_a_dataflash_log_without_imu_or_with_a_slow_one_is_refused(tmp_path, capsys):
    assert run_import('dataflash', ardupilot_bin(tmp_path / 'a.bin', imu=False),
                      tmp_path / 'bag') == 1
    assert 'no IMU' in one_error(capsys)
    assert run_import('dataflash', ardupilot_bin(tmp_path / 'b.bin', imu_hz=25.0),
                      tmp_path / 'bag') == 1
    assert 'the IMU (IMU[0]) is logged at 25.0 Hz' in one_error(capsys)


def test_every_import_command_answers_help(capsys):
    for argv in (['import', '--help'], ['import', 'ulog', '--help'],
                 ['import', 'dataflash', '--help']):
        with pytest.raises(SystemExit) as exc:
            cli.main(argv)
        assert exc.value.code == 0
    assert '--start' in capsys.readouterr().out
