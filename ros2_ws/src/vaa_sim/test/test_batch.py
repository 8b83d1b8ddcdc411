"""Batch runs fly the scenario and write a bag that independent readers accept."""

import math

import numpy as np
import pytest
from rosbags.highlevel import AnyReader

from vaa_sim import ros_batch, scenario
from vaa_sim.params import ParameterError


@pytest.fixture(scope='module')
def figure8_bag(tmp_path_factory):
    out = tmp_path_factory.mktemp('batch') / 'f8'
    result = ros_batch.run_batch(scenario.load('figure8'), 60.0, 1, out)
    return out, result


def read_topic(bag, topic):
    with AnyReader([bag]) as reader:
        conns = [c for c in reader.connections if c.topic == topic]
        return [(t, reader.deserialize(raw, c.msgtype))
                for c, t, raw in reader.messages(connections=conns)]


def rate(messages):
    stamps = [m.header.stamp.sec + m.header.stamp.nanosec * 1e-9 for _, m in messages]
    return (len(stamps) - 1) / (stamps[-1] - stamps[0])


def test_figure8_bag_has_200_hz_imu_40_hz_vehicle_mocap_and_truth(figure8_bag):
    bag, result = figure8_bag
    assert rate(read_topic(bag, '/uav/imu')) == pytest.approx(200.0, rel=0.01)
    assert rate(read_topic(bag, '/uav/mocap/pose')) == pytest.approx(40.0, rel=0.05)
    assert len(read_topic(bag, '/sim/truth')) == result.counts['/sim/truth'] > 11000
    assert result.landed and not result.crashed


def test_every_topic_of_a_live_recording_is_in_the_bag_with_its_type(figure8_bag):
    bag, _ = figure8_bag
    with AnyReader([bag]) as reader:
        types = {c.topic: c.msgtype for c in reader.connections}
    assert types == {topic: type_name for topic, (type_name, _) in ros_batch.TOPICS.items()}


def test_truth_shows_the_figure_eight_flown(figure8_bag):
    bag, _ = figure8_bag
    truth = [m for _, m in read_topic(bag, '/sim/truth')]
    t = np.array([m.header.stamp.sec + m.header.stamp.nanosec * 1e-9 for m in truth])
    t -= t[0]
    pos = np.array([[m.position.x, m.position.y, m.position.z] for m in truth])
    during = (t > 10.0) & (t < 48.0)
    w = 2 * math.pi / 20.0
    tau = t[during] - 8.0
    expected_x = np.cos(w * tau)                           # centre (0, 0), A = 1 m
    expected_y = np.sin(2 * w * tau)
    err = np.hypot(pos[during, 0] - expected_x, pos[during, 1] - expected_y)
    assert np.sqrt(np.mean(err ** 2)) < 0.15
    assert np.all(np.abs(pos[during, 2] + 1.0) < 0.2)      # at 1 m altitude (NED z = -1)


def test_imu_at_rest_reads_plus_g_on_flu_z_before_takeoff(figure8_bag):
    bag, _ = figure8_bag
    first = read_topic(bag, '/uav/imu')[:100]
    z = np.array([m.linear_acceleration.z for _, m in first])
    assert z.mean() == pytest.approx(9.81, abs=0.2)
    assert first[0][1].orientation_covariance[0] == -1.0
    assert first[0][1].header.frame_id == 'base_link'


def test_mocap_pose_is_in_map_enu(figure8_bag):
    bag, _ = figure8_bag
    poses = [m for _, m in read_topic(bag, '/gs/mocap/pose')]
    truth = [m for _, m in read_topic(bag, '/sim/truth')]
    hover = next(p for p in poses if p.header.stamp.sec - poses[0].header.stamp.sec > 6)
    assert hover.header.frame_id == 'map'
    assert hover.pose.position.z == pytest.approx(1.0, abs=0.1)    # up is +z in ENU
    assert truth[1500].position.z == pytest.approx(-1.0, abs=0.1)  # down is +z in NED


def short_run(tmp_path, name, seed, duration=4.0, scenario_name='figure8'):
    out = tmp_path / name
    ros_batch.run_batch(scenario.load(scenario_name), duration, seed, out)
    with AnyReader([out]) as reader:
        return [(c.topic, t, raw) for c, t, raw in reader.messages()]


def test_the_same_seed_gives_byte_identical_bags_and_another_seed_does_not(tmp_path):
    a = short_run(tmp_path, 'a', 7)
    b = short_run(tmp_path, 'b', 7)
    c = short_run(tmp_path, 'c', 8)
    assert a == b
    imu = [raw for topic, _, raw in a if topic == '/uav/imu']
    imu_c = [raw for topic, _, raw in c if topic == '/uav/imu']
    assert imu != imu_c


def test_mocap_dropout_scenario_loses_the_vicon_for_ten_seconds(tmp_path):
    out = tmp_path / 'drop'
    ros_batch.run_batch(scenario.load('mocap_dropout'), 40.0, 2, out)
    stamps = np.array([m.header.stamp.sec + m.header.stamp.nanosec * 1e-9
                       for _, m in read_topic(out, '/gs/mocap/pose')])
    stamps -= ros_batch.DEFAULT_START_TIME
    assert not np.any((stamps > 25.0) & (stamps < 35.0))
    assert np.any(stamps > 35.0) and np.any(stamps < 25.0)


def test_every_shipped_scenario_loads_and_an_unknown_key_is_refused():
    names = scenario.available()
    assert {'hover', 'figure8', 'velocity_steps', 'wind_gusts', 'mocap_dropout',
            'shuttle_x'} <= set(names)
    for name in names:
        scenario.load(name)
    with pytest.raises(ParameterError, match='unknown key'):
        scenario.from_dict('bad', {'winds': {}})
    with pytest.raises(ParameterError, match='unknown parameter'):
        scenario.from_dict('bad', {'sim': {'vehicle': {'mas': 1.0}}})
    with pytest.raises(ParameterError, match='no scenario'):
        scenario.load('no_such_scenario')


def test_scheduled_imu_spike_and_nan_faults_reach_the_imu_stream(tmp_path):
    out = tmp_path / 'faults'
    ros_batch.run_batch(scenario.load('faults_demo'), 14.0, 3, out)
    imu = read_topic(out, '/uav/imu')
    t = np.array([m.header.stamp.sec + m.header.stamp.nanosec * 1e-9 for _, m in imu])
    t -= ros_batch.DEFAULT_START_TIME
    ax = np.array([m.linear_acceleration.x for _, m in imu])
    nan_window = (t > 12.001) & (t < 12.049)
    assert np.all(np.isnan(ax[nan_window])) and nan_window.sum() >= 8
    assert np.nanmax(np.abs(ax[(t >= 10.0) & (t < 10.01)])) > 25.0     # the 30 m/s^2 spike


def test_a_scenario_with_gps_records_enu_gps_velocity_at_its_rate(tmp_path):
    sc = scenario.from_dict('gps', {'sim': {'mocap': {'gps_enabled': True}},
                                    'mission': [{'at': 0.5, 'do': 'takeoff'}]})
    out = tmp_path / 'gps'
    ros_batch.run_batch(sc, 6.0, 1, out)
    gps = read_topic(out, '/uav/gps/velocity')
    assert rate(gps) == pytest.approx(10.0, rel=0.05)
    assert gps[0][1].header.frame_id == 'map'
    climbing = [m for _, m in gps if 1.5 < m.header.stamp.sec + m.header.stamp.nanosec * 1e-9
                - ros_batch.DEFAULT_START_TIME < 2.0]
    assert all(m.twist.linear.z > 0.2 for m in climbing)     # climbing = +z up in ENU


def test_an_airborne_scenario_starts_in_steady_flight_armed_and_stays_in_the_air(tmp_path):
    sc = scenario.load('foreign_figure8')
    bag = tmp_path / 'air'
    result = ros_batch.run_batch(sc, 3.0, 1, bag)
    assert not result.landed and not result.crashed
    with AnyReader([bag]) as reader:
        conns = [c for c in reader.connections if c.topic == '/sim/truth']
        truth = [reader.deserialize(raw, c.msgtype)
                 for c, _, raw in reader.messages(connections=conns)]
    first = truth[0]
    assert first.armed and not first.landed
    assert first.position.z == pytest.approx(-1.5, abs=0.01)
    assert first.velocity.y == pytest.approx(1.795, abs=0.01)     # moving, as configured
    assert max(abs(t.position.z + 1.5) for t in truth) < 0.3      # no drop at the start


def test_overrides_set_nested_values_and_unknown_names_are_still_refused():
    sc = scenario.load('hover', {'sim.vehicle.mass': 1.95, 'sim.wind.mean_ned': [1, 2, 0]})
    assert sc.sim.vehicle.mass == 1.95 and sc.sim.wind.mean_ned == (1.0, 2.0, 0.0)
    with pytest.raises(ParameterError, match='masss'):
        scenario.load('hover', {'sim.vehicle.masss': 1.0})
    with pytest.raises(ParameterError, match='not a mapping'):
        scenario.load('hover', {'duration.x': 1.0})
    with pytest.raises(ParameterError, match='airborne'):
        scenario.load('hover', {'sim.initial_velocity_ned': [1.0, 0.0, 0.0]})
