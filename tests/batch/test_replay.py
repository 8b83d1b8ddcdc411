"""``vaa replay`` reads bags from other writers and fails clearly on bad input."""

from __future__ import annotations

import re
import subprocess
import sys

import pytest
from rosbags.highlevel import AnyReader
from rosbags.rosbag2 import StoragePlugin, Writer
from rosbags.typesys import Stores, get_typestore

from vaa_sim import ros_batch, scenario
from vaa_tools import evaluate

STANDARD = {'/uav/imu': 'sensor_msgs/msg/Imu', '/uav/mag': 'sensor_msgs/msg/MagneticField',
            '/uav/mocap/pose': 'geometry_msgs/msg/PoseStamped'}


def vaa(*args):
    return subprocess.run([sys.executable, '-m', 'vaa_tools.cli', *args], capture_output=True,
                          text=True, check=False)


@pytest.fixture(scope='module')
def sim_bag(tmp_path_factory):
    bag = tmp_path_factory.mktemp('replay') / 'sim'
    ros_batch.run_batch(scenario.load('hover'), 20.0, 3, bag)
    return bag


def copy_with_rosbags(src, dst, topics):
    """Re-write the standard topics with the rosbags library (another writer, v9 metadata)."""
    store = get_typestore(Stores.ROS2_JAZZY)
    with AnyReader([src]) as reader, Writer(dst, version=9,
                                            storage_plugin=StoragePlugin.MCAP) as writer:
        conns = {c.topic: c for c in reader.connections if c.topic in topics}
        out = {t: writer.add_connection(t, topics[t], typestore=store) for t in conns}
        for conn, stamp, raw in reader.messages(connections=list(conns.values())):
            writer.write(out[conn.topic], stamp, raw)


def test_a_bag_written_by_rosbags_with_only_the_three_standard_topics_replays(
        sim_bag, tmp_path):
    other = tmp_path / 'other'
    copy_with_rosbags(sim_bag, other, STANDARD)
    result = vaa('replay', str(other), '-o', str(tmp_path / 'est'))
    assert result.returncode == 0, result.stderr
    with AnyReader([tmp_path / 'est']) as reader:
        counts = {c.topic: c.msgcount for c in reader.connections}
    assert counts['/uav/estimator/state'] == counts['/uav/estimator/odom'] > 3900
    assert counts['/uav/velocity/measured'] > 700
    m = evaluate.metrics(evaluate.load_truth(sim_bag),
                         evaluate.load_estimates(tmp_path / 'est'), start=10.0)
    assert m['tilt_rms_deg'] < 0.5 and m['velocity_world_rms'] < 0.05
    # where the time went: the four parts named, reading and filtering measured
    parts = re.search(r'in [0-9.]+ s \((read [^)]*)\)', result.stdout).group(1)
    named = dict(p.rsplit(' ', 2)[:2] for p in parts.split(', '))
    assert list(named) == ['read', 'filters', 'mocap velocity', 'write']
    assert float(named['read']) > 0 and float(named['filters']) > 0


def test_replay_is_deterministic(sim_bag, tmp_path):
    for name in ('a', 'b'):
        assert vaa('replay', str(sim_bag), '-o', str(tmp_path / name)).returncode == 0
    with AnyReader([tmp_path / 'a']) as ra, AnyReader([tmp_path / 'b']) as rb:
        assert [raw for _, _, raw in ra.messages()] == [raw for _, _, raw in rb.messages()]


def test_a_missing_topic_is_a_one_line_error_and_exit_1(sim_bag, tmp_path):
    result = vaa('replay', str(sim_bag), '-o', str(tmp_path / 'x'), '--mag-topic', '/nope')
    assert result.returncode == 1
    assert result.stderr.strip().count('\n') == 0 and '/nope' in result.stderr
    assert not (tmp_path / 'x').exists()


def test_a_wrong_type_and_a_corrupt_bag_are_one_line_errors(sim_bag, tmp_path):
    wrong = vaa('replay', str(sim_bag), '-o', str(tmp_path / 'w'), '--imu-topic', '/uav/esc')
    assert wrong.returncode == 1 and 'expected sensor_msgs/msg/Imu' in wrong.stderr
    corrupt = tmp_path / 'corrupt'
    corrupt.mkdir()
    (corrupt / 'metadata.yaml').write_text((sim_bag / 'metadata.yaml').read_text())
    (corrupt / 'sim_0.mcap').write_bytes(b'\x89MCAP0\r\n' + b'\x00' * 50)
    bad = vaa('replay', str(corrupt), '-o', str(tmp_path / 'c'))
    assert bad.returncode == 1 and bad.stderr.startswith('vaa replay: error:')
    assert bad.stderr.strip().count('\n') == 0


def test_help_documents_the_topics_and_the_output(sim_bag):
    result = vaa('replay', '--help')
    assert result.returncode == 0
    for word in ('--imu-topic', '--mag-topic', '--mocap-topic', '--esc-topic', '--params',
                 '/uav/estimator/state', 'metadata v8 or v9'):
        assert word in result.stdout
