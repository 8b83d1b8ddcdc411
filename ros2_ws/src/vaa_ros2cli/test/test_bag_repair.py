"""`vaa bag repair` recovers what a killed recorder left and regenerates metadata.yaml."""

from __future__ import annotations

import shutil
from pathlib import Path

import pytest
import yaml
from rclpy.serialization import serialize_message
from rosbags.rosbag2 import Reader
from sensor_msgs.msg import Imu

from vaa_bag import BagError, BagWriter, McapWalker, QosProfile, iter_messages, type_hash
from vaa_ros2cli.bag.repair import repair_bag

T0 = 1_791_340_443_504_644_767
IMU = 'sensor_msgs/msg/Imu'
STATE = 'vaa_msgs/msg/EstimatorState'
IMU_QOS = QosProfile(reliability='best_effort', depth=5)


def imu_bytes(i: int) -> bytes:
    msg = Imu()
    msg.angular_velocity.x = float(i)
    return serialize_message(msg)


def metadata_of(bag_dir: Path) -> dict:
    return yaml.safe_load((bag_dir / 'metadata.yaml').read_text())['rosbag2_bagfile_information']


def killed_recording(tmp_path: Path, n: int, name: str = 'run', **kwargs) -> tuple[Path, list]:
    """A bag as a SIGKILL leaves it: the files on disk at that instant, the writer never closed."""
    live = tmp_path / 'live' / name
    bag = BagWriter(live, chunk_size=kwargs.pop('chunk_size', 3000), **kwargs)
    bag.add_topic('/uav/imu', IMU, IMU_QOS)
    bag.add_topic('/uav/estimator/state', STATE)      # registered, nothing written
    payloads = [imu_bytes(i) for i in range(n)]
    for i, data in enumerate(payloads):
        bag.write('/uav/imu', data, T0 + i * 5_000_000, T0 + i * 5_000_000 - 7)
    dead = tmp_path / name
    shutil.copytree(live, dead)
    bag.close()
    return dead, payloads


def test_a_bag_without_footer_or_metadata_is_rewritten_and_rosbags_reads_it(tmp_path):
    bag, payloads = killed_recording(tmp_path, 100)
    assert not (bag / 'metadata.yaml').exists()
    expected = sum(1 for _ in McapWalker(bag / 'run_0.mcap').messages())
    assert 0 < expected < 100
    report = repair_bag(bag)
    assert report.messages == expected
    assert [f.status for f in report.files] == ['rewritten']
    assert 'without a footer' in report.files[0].detail
    assert report.lines()[-1].startswith(f'Recovered {expected} messages on 2 topics')
    info = metadata_of(bag)
    assert info['message_count'] == expected and info['relative_file_paths'] == ['run_0.mcap']
    assert info['starting_time'] == {'nanoseconds_since_epoch': T0}
    topics = {t['topic_metadata']['name']: t for t in info['topics_with_message_count']}
    assert {n: t['message_count'] for n, t in topics.items()} == {
        '/uav/imu': expected, '/uav/estimator/state': 0}
    imu = topics['/uav/imu']['topic_metadata']
    assert imu['offered_qos_profiles'] == [IMU_QOS.to_dict()]
    assert imu['type_description_hash'] == type_hash(IMU) and imu['type'] == IMU
    with Reader(bag) as reader:
        got = [(raw, t) for _, t, raw in reader.messages()]
    assert got == [(payloads[i], T0 + i * 5_000_000) for i in range(expected)]
    again = list(iter_messages(bag))
    assert [m.publish_time_ns for m in again] == [T0 + i * 5_000_000 - 7
                                                  for i in range(expected)]


def test_a_complete_bag_is_left_as_it_is_and_its_metadata_regenerated_identically(tmp_path):
    with BagWriter(tmp_path / 'ok', max_bag_size=12_000, chunk_size=2000,
                   custom_data={'pilot': 'sim'}) as writer:
        writer.add_topic('/uav/imu', IMU, IMU_QOS)
        for i in range(200):
            writer.write('/uav/imu', imu_bytes(i), T0 + i * 1000)
    before = {p.name: p.read_bytes() for p in (tmp_path / 'ok').glob('*.mcap')}
    original = metadata_of(tmp_path / 'ok')
    (tmp_path / 'ok' / 'metadata.yaml').unlink()
    (tmp_path / 'ok' / 'metadata.yaml').write_text(yaml.safe_dump(
        {'rosbag2_bagfile_information': {'custom_data': {'pilot': 'sim'}}}))
    report = repair_bag(tmp_path / 'ok')
    assert {f.status for f in report.files} == {'complete'} and len(report.files) > 2
    assert {p.name: p.read_bytes() for p in (tmp_path / 'ok').glob('*.mcap')} == before
    assert metadata_of(tmp_path / 'ok') == original


def test_a_split_recording_killed_midway_gets_every_file_listed(tmp_path):
    bag, payloads = killed_recording(tmp_path, 300, max_bag_size=10_000)
    listed = metadata_of(bag)['relative_file_paths']        # written at the last split
    on_disk = sorted((p.name for p in bag.glob('*.mcap')),
                     key=lambda n: int(n.split('_')[-1].split('.')[0]))
    assert listed == on_disk[:-1]
    report = repair_bag(bag)
    assert [f.status for f in report.files] == ['complete'] * len(listed) + ['rewritten']
    info = metadata_of(bag)
    assert info['relative_file_paths'] == on_disk
    with Reader(bag) as reader:
        got = [raw for _, _, raw in reader.messages()]
    assert got == payloads[:len(got)] and len(got) == report.messages == info['message_count']
    assert len(got) > 300 - 40


def test_a_file_compressed_recording_gets_its_open_file_compressed_too(tmp_path):
    bag, payloads = killed_recording(tmp_path, 300, max_bag_size=10_000,
                                     file_compression='zstd')
    assert list(bag.glob('*.mcap')) and list(bag.glob('*.mcap.zstd'))
    report = repair_bag(bag)
    info = metadata_of(bag)
    assert (info['compression_format'], info['compression_mode']) == ('zstd', 'FILE')
    assert all(name.endswith('.mcap.zstd') for name in info['relative_file_paths'])
    assert not list(bag.glob('*.mcap'))
    with Reader(bag) as reader:
        got = [raw for _, _, raw in reader.messages()]
    assert got == payloads[:len(got)] and len(got) == report.messages


def test_dry_run_reports_and_writes_nothing(tmp_path):
    bag, _ = killed_recording(tmp_path, 80)
    before = (bag / 'run_0.mcap').read_bytes()
    report = repair_bag(bag, dry_run=True)
    assert report.messages > 0 and 'would write' in report.lines()[-1]
    assert (bag / 'run_0.mcap').read_bytes() == before
    assert not (bag / 'metadata.yaml').exists()
    assert sorted(p.name for p in bag.iterdir()) == ['run_0.mcap']


def test_keep_damaged_keeps_the_original_beside_the_repaired_file(tmp_path):
    bag, _ = killed_recording(tmp_path, 80)
    before = (bag / 'run_0.mcap').read_bytes()
    repair_bag(bag, keep_damaged=True)
    assert (bag / 'run_0.mcap.damaged').read_bytes() == before
    assert metadata_of(bag)['relative_file_paths'] == ['run_0.mcap']


def test_a_file_that_is_not_mcap_is_reported_and_left_out(tmp_path):
    bag, _ = killed_recording(tmp_path, 80)
    (bag / 'run_1.mcap').write_bytes(b'garbage' * 10)
    report = repair_bag(bag)
    statuses = {f.name: f.status for f in report.files}
    assert statuses == {'run_0.mcap': 'rewritten', 'run_1.mcap': 'unreadable'}
    assert metadata_of(bag)['relative_file_paths'] == ['run_0.mcap']
    assert (bag / 'run_1.mcap').read_bytes() == b'garbage' * 10


def test_a_file_killed_before_its_first_chunk_keeps_its_topics_with_no_messages(tmp_path):
    bag, _ = killed_recording(tmp_path, 3, chunk_size=100_000)
    report = repair_bag(bag)
    assert report.messages == 0 and report.files[0].status == 'rewritten'
    info = metadata_of(bag)
    assert info['message_count'] == 0
    assert [t['topic_metadata']['name'] for t in info['topics_with_message_count']] == [
        '/uav/imu', '/uav/estimator/state']
    with Reader(bag) as reader:
        assert reader.message_count == 0


def test_a_directory_without_mcap_files_is_an_error(tmp_path):
    (tmp_path / 'empty').mkdir()
    with pytest.raises(BagError, match='no .mcap'):
        repair_bag(tmp_path / 'empty')
    with pytest.raises(BagError, match='not a bag directory'):
        repair_bag(tmp_path / 'missing')
