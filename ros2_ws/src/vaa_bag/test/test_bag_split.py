"""Splitting, file compression, crash-safe flushing and the truncation-tolerant MCAP walker."""

from __future__ import annotations

import shutil
from pathlib import Path

import pytest
import yaml
from mcap.reader import make_reader
from rclpy.serialization import serialize_message
from rosbags.rosbag2 import Reader
from sensor_msgs.msg import Imu

from vaa_bag import (
    BagError,
    BagWriter,
    McapWalker,
    QosProfile,
    iter_messages,
    summarize,
    type_hash,
)

T0 = 1_791_340_443_504_644_767
IMU = 'sensor_msgs/msg/Imu'
STRING = 'std_msgs/msg/String'


def imu_bytes(i: int) -> bytes:
    msg = Imu()
    msg.header.frame_id = 'base_link'
    msg.angular_velocity.x = float(i)
    return serialize_message(msg)


def metadata_of(bag_dir: Path) -> dict:
    return yaml.safe_load((bag_dir / 'metadata.yaml').read_text())['rosbag2_bagfile_information']


def write_stream(bag_dir: Path, n: int, step_ns: int = 5_000_000, **kwargs) -> list[bytes]:
    payloads = [imu_bytes(i) for i in range(n)]
    with BagWriter(bag_dir, **kwargs) as bag:
        bag.add_topic('/uav/imu', IMU, QosProfile(reliability='best_effort', depth=5))
        bag.add_topic('/idle', STRING)
        for i, data in enumerate(payloads):
            bag.write('/uav/imu', data, T0 + i * step_ns, T0 + i * step_ns - 1000)
    return payloads


def test_a_size_limit_splits_into_numbered_files_that_metadata_lists_with_their_counts(tmp_path):
    payloads = write_stream(tmp_path / 'big', 400, max_bag_size=20_000, chunk_size=4096)
    info = metadata_of(tmp_path / 'big')
    names = info['relative_file_paths']
    assert len(names) > 3
    assert names == [f'big_{k}.mcap' for k in range(len(names))]
    assert sorted(p.name for p in (tmp_path / 'big').glob('*.mcap')) == sorted(names)
    assert [f['path'] for f in info['files']] == names
    assert sum(f['message_count'] for f in info['files']) == info['message_count'] == 400
    for name in names[:-1]:   # a file is closed once it reaches the limit, not much later
        assert (tmp_path / 'big' / name).stat().st_size < 20_000 + 4096 + 16_000
    starts = [f['starting_time']['nanoseconds_since_epoch'] for f in info['files']]
    assert starts == sorted(starts) and starts[0] == T0
    with Reader(tmp_path / 'big') as reader:
        assert [raw for _, _, raw in reader.messages()] == payloads
        assert {c.topic for c in reader.connections} == {'/uav/imu', '/idle'}
    assert [m.data for m in iter_messages(tmp_path / 'big')] == payloads


def test_every_split_file_is_a_complete_mcap_file_with_all_channels(tmp_path):
    write_stream(tmp_path / 'b', 300, max_bag_size=15_000, chunk_size=2048)
    for path in sorted((tmp_path / 'b').glob('*.mcap')):
        with open(path, 'rb') as stream:
            summary = make_reader(stream).get_summary()
        assert {c.topic for c in summary.channels.values()} == {'/uav/imu', '/idle'}
        channel = next(c for c in summary.channels.values() if c.topic == '/uav/imu')
        assert channel.metadata['topic_type_hash'] == type_hash(IMU)
        assert summary.statistics.message_count > 0


def test_a_duration_limit_starts_a_new_file_at_each_period_of_log_time(tmp_path):
    write_stream(tmp_path / 'd', 100, step_ns=100_000_000, max_bag_duration_ns=2_000_000_000)
    info = metadata_of(tmp_path / 'd')
    assert [f['message_count'] for f in info['files']] == [20] * 5   # 10 s in 2 s files
    assert [f['duration']['nanoseconds'] for f in info['files']] == [1_900_000_000] * 5
    assert info['duration'] == {'nanoseconds': 9_900_000_000}


def test_metadata_is_rewritten_at_each_split_so_finished_files_are_listed_during_recording(
        tmp_path):
    bag = BagWriter(tmp_path / 'live', max_bag_size=8_000, chunk_size=1024)
    bag.add_topic('/uav/imu', IMU)
    i = 0
    while len(bag.files) < 3:
        bag.write('/uav/imu', imu_bytes(i), T0 + i)
        i += 1
    listed = metadata_of(tmp_path / 'live')['relative_file_paths']
    assert listed == bag.files[:2]
    bag.close()
    assert metadata_of(tmp_path / 'live')['message_count'] == i


def test_file_compression_writes_zstd_files_that_rosbags_and_iter_messages_read(tmp_path):
    payloads = write_stream(tmp_path / 'z', 300, max_bag_size=20_000, chunk_size=4096,
                            file_compression='zstd')
    info = metadata_of(tmp_path / 'z')
    assert (info['compression_format'], info['compression_mode']) == ('zstd', 'FILE')
    assert info['relative_file_paths'][0] == 'z_0.mcap.zstd'
    assert all(n.endswith('.mcap.zstd') for n in info['relative_file_paths'])
    assert not list((tmp_path / 'z').glob('*.mcap'))
    with Reader(tmp_path / 'z') as reader:
        assert [raw for _, _, raw in reader.messages()] == payloads
    assert [m.data for m in iter_messages(tmp_path / 'z')] == payloads


def test_custom_data_and_several_offered_profiles_are_stored(tmp_path):
    profiles = [QosProfile(), QosProfile(reliability='best_effort', depth=5)]
    with BagWriter(tmp_path / 'c', custom_data={'vehicle': 'uav1'}) as bag:
        bag.add_topic('/uav/imu', IMU, profiles, type_hash='RIHS01_' + 'ab' * 32)
        bag.write('/uav/imu', imu_bytes(0), T0)
    info = metadata_of(tmp_path / 'c')
    assert info['custom_data'] == {'vehicle': 'uav1'}
    topic = info['topics_with_message_count'][0]['topic_metadata']
    assert topic['offered_qos_profiles'] == [p.to_dict() for p in profiles]
    assert topic['type_description_hash'] == 'RIHS01_' + 'ab' * 32
    with Reader(tmp_path / 'c') as reader:
        assert len(reader.connections[0].ext.offered_qos_profiles) == 2


@pytest.mark.parametrize('kwargs, named', [
    ({'max_bag_size': -1}, 'max_bag_size'), ({'max_bag_duration_ns': 1.5}, 'max_bag_duration_ns'),
    ({'file_compression': 'lz4'}, 'file_compression'), ({'custom_data': {'a': 1}}, 'custom_data'),
])
def test_invalid_split_and_compression_options_are_refused_naming_them(tmp_path, kwargs, named):
    with pytest.raises(BagError, match=named):
        BagWriter(tmp_path / 'x', **kwargs)


def test_a_type_hash_that_is_not_rihs01_is_refused(tmp_path):
    with BagWriter(tmp_path / 'h') as bag, pytest.raises(BagError, match='RIHS01'):
        bag.add_topic('/uav/imu', IMU, type_hash='md5:1234')


# --- crash safety -----------------------------------------------------------------------------

def snapshot(bag_dir: Path, into: Path) -> Path:
    """What a SIGKILL at this instant would leave on disk (the OS has every flushed byte)."""
    shutil.copytree(bag_dir, into)
    return into


def test_complete_chunks_are_on_disk_before_close_and_flush_closes_the_open_chunk(tmp_path):
    bag = BagWriter(tmp_path / 'k', chunk_size=3000)
    bag.add_topic('/uav/imu', IMU)
    payloads = [imu_bytes(i) for i in range(40)]
    for i, data in enumerate(payloads):
        bag.write('/uav/imu', data, T0 + i)
    killed = snapshot(tmp_path / 'k', tmp_path / 'killed')
    walker = McapWalker(killed / 'k_0.mcap')
    got = [m.data for m in walker.messages()]
    assert 0 < len(got) < 40 and got == payloads[:len(got)]   # whole chunks only
    assert not walker.result.complete and walker.result.bad_chunks == 0
    assert bag.open_chunk_bytes > 0
    bag.flush()
    assert bag.open_chunk_bytes == 0
    flushed = snapshot(tmp_path / 'k', tmp_path / 'flushed')
    assert [m.data for m in McapWalker(flushed / 'k_0.mcap').messages()] == payloads
    bag.close()


def test_the_walker_reads_a_complete_file_to_its_footer(tmp_path):
    payloads = write_stream(tmp_path / 'w', 50, chunk_size=2000, compression='zstd')
    walker = McapWalker(tmp_path / 'w' / 'w_0.mcap')
    messages = list(walker.messages())
    assert [m.data for m in messages] == payloads
    assert [m.sequence for m in messages] == list(range(1, 51))
    assert messages[0].publish_time == T0 - 1000
    result = walker.result
    assert result.complete and result.data_end and result.problem is None
    assert result.profile == 'ros2' and result.chunk_compression == 'zstd'
    assert {c.topic for c in result.channels.values()} == {'/uav/imu', '/idle'}
    assert {s.name for s in result.schemas.values()} == {IMU, STRING}


@pytest.mark.parametrize('cut', [0.9, 0.5, 0.2])
def test_the_walker_recovers_the_chunks_before_a_cut_and_says_where_it_stopped(tmp_path, cut):
    payloads = write_stream(tmp_path / 't', 200, chunk_size=3000)
    path = tmp_path / 't' / 't_0.mcap'
    data = path.read_bytes()
    path.write_bytes(data[:int(len(data) * cut)])
    walker = McapWalker(path)
    got = [m.data for m in walker.messages()]
    assert got == payloads[:len(got)]
    assert len(got) >= int(200 * cut) - 60     # at most a chunk and the summary are lost
    assert not walker.result.complete and 'byte' in walker.result.problem


def test_the_walker_skips_a_corrupt_chunk_and_reads_the_ones_after_it(tmp_path):
    payloads = write_stream(tmp_path / 'c', 100, chunk_size=3000)
    path = tmp_path / 'c' / 'c_0.mcap'
    data = bytearray(path.read_bytes())
    first_chunk = data.index(b'\x06', 8 + 9)       # after the magic and the Header
    while data[first_chunk + 1:first_chunk + 9] == b'\x00' * 8:
        first_chunk = data.index(b'\x06', first_chunk + 1)
    walker = McapWalker(path)
    full = list(walker.messages())
    data[first_chunk + 200] ^= 0xFF                  # flip a byte inside the first chunk
    path.write_bytes(bytes(data))
    walker = McapWalker(path)
    got = [m.data for m in walker.messages()]
    assert walker.result.bad_chunks == 1 and walker.result.complete
    assert 0 < len(got) < len(full) and got == payloads[len(payloads) - len(got):]


def test_the_walker_refuses_a_file_that_is_not_mcap(tmp_path):
    path = tmp_path / 'x.mcap'
    path.write_bytes(b'not an mcap file at all')
    with pytest.raises(BagError, match='not an MCAP file'):
        list(McapWalker(path).messages())


# --- summaries --------------------------------------------------------------------------------

def test_summarize_reads_a_bag_directory_and_a_lone_mcap_file_alike(tmp_path):
    write_stream(tmp_path / 's', 30)
    bag = summarize(tmp_path / 's')
    lone = summarize(tmp_path / 's' / 's_0.mcap')
    for summary in (bag, lone):
        counts = {t['topic_metadata']['name']: t['message_count'] for t in summary.topics()}
        assert counts == {'/uav/imu': 30, '/idle': 0}
        assert summary.info['starting_time'] == {'nanoseconds_since_epoch': T0}
        assert summary.info['duration'] == {'nanoseconds': 29 * 5_000_000}
        assert summary.bag_size == (tmp_path / 's' / 's_0.mcap').stat().st_size
    imu = next(t for t in lone.topics() if t['topic_metadata']['name'] == '/uav/imu')
    assert imu['topic_metadata']['offered_qos_profiles'][0]['reliability'] == 'best_effort'
    assert [m.data for m in iter_messages(tmp_path / 's' / 's_0.mcap')] == [
        m.data for m in iter_messages(tmp_path / 's')]


def test_summarize_of_a_truncated_lone_file_points_to_repair(tmp_path):
    write_stream(tmp_path / 'r', 30)
    path = tmp_path / 'r' / 'r_0.mcap'
    path.write_bytes(path.read_bytes()[:-100])
    with pytest.raises(BagError, match='vaa bag repair'):
        summarize(path)


def test_iter_messages_filters_by_topic_and_time(tmp_path):
    payloads = write_stream(tmp_path / 'f', 20)
    got = list(iter_messages(tmp_path / 'f', topics=['/uav/imu'], start_ns=T0 + 5 * 5_000_000,
                             end_ns=T0 + 10 * 5_000_000))
    assert [m.data for m in got] == payloads[5:10]
    assert list(iter_messages(tmp_path / 'f', topics=['/idle'])) == []
