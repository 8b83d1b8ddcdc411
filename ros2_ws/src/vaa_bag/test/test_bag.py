"""The rosbag2 bag writer makes bags that rosbags, mcap and mcap_ros2 read back exactly."""

from __future__ import annotations

import array
import dataclasses
import json
import os
import re
import shutil
from pathlib import Path
from types import SimpleNamespace

import numpy as np
import pytest
import yaml
from ament_index_python.packages import get_package_share_directory
from geometry_msgs.msg import Quaternion, Vector3
from mcap.reader import make_reader
from mcap_ros2.decoder import DecoderFactory
from rclpy.serialization import serialize_message
from rosbags.rosbag2 import Reader
from rosbags.typesys import Stores, get_types_from_msg, get_typestore
from sensor_msgs.msg import Imu
from std_msgs.msg import Header

from vaa_bag import BagError, BagWriter, QosProfile, message_definition, type_hash
from vaa_bag.reader import iter_messages
from vaa_msgs.msg import EstimatorState

T0 = 1_791_340_443_504_644_767  # [ns] a Unix time with all nanosecond digits in use
IMU = 'sensor_msgs/msg/Imu'
STATE = 'vaa_msgs/msg/EstimatorState'
IMU_QOS = QosProfile(reliability='best_effort', durability='volatile', history='keep_last',
                     depth=5)
STATE_QOS = QosProfile()
LATCHED_QOS = QosProfile(durability='transient_local', depth=1)
RIHS01 = re.compile(r'^RIHS01_[0-9a-f]{64}$')


def stamp(t_ns: int) -> Header:
    header = Header(frame_id='base_link')
    header.stamp.sec, header.stamp.nanosec = divmod(t_ns, 1_000_000_000)
    return header


def imu_message(i: int, t_ns: int) -> Imu:
    return Imu(
        header=stamp(t_ns),
        orientation=Quaternion(x=0.01 * i, y=-0.02, z=0.3, w=0.95),
        orientation_covariance=[-1.0] + [0.0] * 8,
        angular_velocity=Vector3(x=0.1 * i, y=-0.25, z=1e-9),
        angular_velocity_covariance=[1e-4 * (k + 1) for k in range(9)],
        linear_acceleration=Vector3(x=0.5, y=-0.125 * i, z=-9.80665),
        linear_acceleration_covariance=[float(k) for k in range(9)],
    )


def state_message(i: int, t_ns: int) -> EstimatorState:
    msg = EstimatorState(
        header=stamp(t_ns), status=EstimatorState.STATUS_OK, initialized=True,
        inertial_aiding=bool(i % 2), attitude=Quaternion(x=0.1, y=0.2, z=0.3, w=0.927),
        velocity_body=Vector3(x=1.5 + i, y=-0.5, z=0.25),
        wind_world=Vector3(x=-3.0, y=2.0, z=0.0),
        scale_body_filter=1.0, scale_inertial_filter=0.999, drag_coefficient=0.32,
        drag_adapting=True, velocity_innovation_world=0.01 * i, aiding_age=float('inf'),
        rejected_imu_samples=4_000_000_000, aiding_resets=i)
    msg.header.frame_id = 'ned'
    return msg


def plain(obj):
    """Field values of an rclpy, rosbags or mcap_ros2 message as nested dicts and lists."""
    if isinstance(obj, np.generic):
        return obj.item()
    if isinstance(obj, bool | int | float | str):
        return obj
    if isinstance(obj, list | tuple | np.ndarray | array.array):
        return [plain(x) for x in obj]
    if hasattr(obj, 'get_fields_and_field_types'):
        return {k: plain(getattr(obj, k)) for k in obj.get_fields_and_field_types()}
    if dataclasses.is_dataclass(obj):
        return {f.name: plain(getattr(obj, f.name)) for f in dataclasses.fields(obj)
                if not f.name.startswith('__') and not f.name.isupper()}  # no constants
    if isinstance(obj, SimpleNamespace):
        return {k: plain(getattr(obj, k)) for k in obj.__slots__}
    raise TypeError(f'cannot compare {type(obj)}')


@pytest.fixture(scope='module')
def recorded(tmp_path_factory):
    """A bag of 6 IMU samples (200 Hz) and 3 estimator states, and what was written."""
    bag_dir = tmp_path_factory.mktemp('bags') / 'flight'
    written = []
    with BagWriter(bag_dir) as bag:
        bag.add_topic('/uav/imu', IMU, IMU_QOS)
        bag.add_topic('/uav/estimator/state', STATE, STATE_QOS)
        bag.add_topic('/gs/fsm/state', STATE, LATCHED_QOS)  # registered, never written
        for i in range(6):
            t = T0 + i * 5_000_000
            msg = imu_message(i, t)
            written.append(('/uav/imu', IMU, msg, serialize_message(msg), t, t - 250_000))
            bag.write('/uav/imu', written[-1][3], t, t - 250_000)
            if i % 2:
                t += 1_000_000
                msg = state_message(i, t)
                written.append(('/uav/estimator/state', STATE, msg, serialize_message(msg), t, t))
                bag.write('/uav/estimator/state', written[-1][3], t)
    return bag_dir, written


def rosbags_typestore():
    store = get_typestore(Stores.ROS2_JAZZY)
    msg_file = Path(get_package_share_directory('vaa_msgs')) / 'msg' / 'EstimatorState.msg'
    store.register(get_types_from_msg(msg_file.read_text(encoding='utf-8'), STATE))
    return store


def metadata_of(bag_dir: Path) -> dict:
    text = (bag_dir / 'metadata.yaml').read_text(encoding='utf-8')
    return yaml.safe_load(text)['rosbag2_bagfile_information']


def write_imu_bag(bag_dir: Path, times_ns: list[int], **kwargs) -> list[bytes]:
    payloads = [serialize_message(imu_message(i, t)) for i, t in enumerate(times_ns)]
    with BagWriter(bag_dir, **kwargs) as bag:
        bag.add_topic('/uav/imu', IMU, IMU_QOS)
        for data, t in zip(payloads, times_ns, strict=True):
            bag.write('/uav/imu', data, t)
    return payloads


# --- read back by independent readers ------------------------------------------------------

def test_rosbags_reads_back_every_message_with_identical_fields_times_and_order(recorded):
    bag_dir, written = recorded
    store = rosbags_typestore()
    with Reader(bag_dir) as reader:
        assert reader.message_count == len(written)
        assert reader.duration == written[-1][4] - written[0][4] + 1  # rosbags: end inclusive
        counts = {c.topic: c.msgcount for c in reader.connections}
        assert counts == {'/uav/imu': 6, '/uav/estimator/state': 3, '/gs/fsm/state': 0}
        got = [(c.topic, c.msgtype, raw, t) for c, t, raw in reader.messages()]
        decoded = [store.deserialize_cdr(raw, msgtype) for _, msgtype, raw, _ in got]
    assert [(topic, msgtype, t) for topic, msgtype, _, t in got] == [
        (topic, msgtype, log) for topic, msgtype, _, _, log, _ in written]
    assert [raw for _, _, raw, _ in got] == [data for _, _, _, data, _, _ in written]
    assert [plain(m) for m in decoded] == [plain(w[2]) for w in written]


def test_mcap_ros2_decodes_every_message_from_the_embedded_schemas(recorded):
    bag_dir, written = recorded
    with open(bag_dir / 'flight_0.mcap', 'rb') as stream:
        reader = make_reader(stream, decoder_factories=[DecoderFactory()])
        got = [(channel.topic, schema.name, message.log_time, message.publish_time, plain(msg))
               for schema, channel, message, msg in reader.iter_decoded_messages()]
    assert got == [(topic, msgtype, log, pub, plain(msg))
                   for topic, msgtype, msg, _, log, pub in written]


def test_mcap_file_has_the_ros2_profile_schemas_channels_and_statistics(recorded):
    bag_dir, written = recorded
    with open(bag_dir / 'flight_0.mcap', 'rb') as stream:
        reader = make_reader(stream)
        header = reader.get_header()
        summary = reader.get_summary()
        sequences: dict[str, list[int]] = {}
        for _, channel, message in reader.iter_messages(log_time_order=False):
            sequences.setdefault(channel.topic, []).append(message.sequence)
    assert (header.profile, header.library) == ('ros2', 'vaa_bag')
    schemas = {s.name: s for s in summary.schemas.values()}
    assert sorted(schemas) == [IMU, STATE]  # one schema per type, shared by two topics
    for name, schema in schemas.items():
        assert schema.encoding == 'ros2msg'
        assert schema.data.decode('utf-8') == message_definition(name)
    channels = {c.topic: c for c in summary.channels.values()}
    for topic, type_name, qos in [('/uav/imu', IMU, IMU_QOS),
                                  ('/uav/estimator/state', STATE, STATE_QOS),
                                  ('/gs/fsm/state', STATE, LATCHED_QOS)]:
        channel = channels[topic]
        assert channel.message_encoding == 'cdr'
        assert summary.schemas[channel.schema_id].name == type_name
        assert set(channel.metadata) == {'offered_qos_profiles', 'topic_type_hash'}
        assert yaml.safe_load(channel.metadata['offered_qos_profiles']) == [qos.to_dict()]
        assert channel.metadata['topic_type_hash'] == type_hash(type_name)
    assert sequences == {'/uav/imu': [1, 2, 3, 4, 5, 6], '/uav/estimator/state': [1, 2, 3]}
    stats = summary.statistics
    assert stats.message_count == len(written)
    assert (stats.message_start_time, stats.message_end_time) == (written[0][4], written[-1][4])
    assert stats.channel_count == 3 and stats.schema_count == 2
    assert summary.chunk_indexes and all(c.compression == '' for c in summary.chunk_indexes)


def test_metadata_yaml_is_version_9_with_counts_times_qos_and_type_hashes(recorded):
    bag_dir, written = recorded
    info = metadata_of(bag_dir)
    start, end = written[0][4], written[-1][4]
    assert info['version'] == 9
    assert info['storage_identifier'] == 'mcap'
    assert info['duration'] == {'nanoseconds': end - start}
    assert info['starting_time'] == {'nanoseconds_since_epoch': start}
    assert info['message_count'] == 9
    assert info['compression_format'] == '' and info['compression_mode'] == ''
    assert info['relative_file_paths'] == ['flight_0.mcap']
    assert info['files'] == [{'path': 'flight_0.mcap',
                              'starting_time': {'nanoseconds_since_epoch': start},
                              'duration': {'nanoseconds': end - start}, 'message_count': 9}]
    assert 'custom_data' in info and info['custom_data'] is None
    assert info['ros_distro'] == 'jazzy'
    topics = {t['topic_metadata']['name']: t for t in info['topics_with_message_count']}
    assert {name: t['message_count'] for name, t in topics.items()} == {
        '/uav/imu': 6, '/uav/estimator/state': 3, '/gs/fsm/state': 0}
    imu = topics['/uav/imu']['topic_metadata']
    assert imu['type'] == IMU and imu['serialization_format'] == 'cdr'
    assert imu['type_description_hash'] == type_hash(IMU)
    assert imu['offered_qos_profiles'] == [{
        'history': 'keep_last', 'depth': 5, 'reliability': 'best_effort',
        'durability': 'volatile',
        'deadline': {'sec': 9223372036, 'nsec': 854775807},
        'lifespan': {'sec': 9223372036, 'nsec': 854775807},
        'liveliness': 'automatic',
        'liveliness_lease_duration': {'sec': 9223372036, 'nsec': 854775807},
        'avoid_ros_namespace_conventions': False}]
    latched = topics['/gs/fsm/state']['topic_metadata']['offered_qos_profiles'][0]
    assert (latched['durability'], latched['depth']) == ('transient_local', 1)


def test_rosbags_sees_the_offered_qos_and_type_hash(recorded):
    bag_dir, _ = recorded
    with Reader(bag_dir) as reader:
        connections = {c.topic: c for c in reader.connections}
    imu = connections['/uav/imu']
    assert imu.digest == type_hash(IMU)
    (qos,) = imu.ext.offered_qos_profiles
    assert (qos.history.name, qos.depth, qos.reliability.name, qos.durability.name) == (
        'KEEP_LAST', 5, 'BEST_EFFORT', 'VOLATILE')
    assert (qos.deadline.sec, qos.deadline.nsec) == (9223372036, 854775807)


def test_zstd_compressed_bag_round_trips(tmp_path):
    times = [T0 + k * 1_000_000 for k in range(50)]
    payloads = write_imu_bag(tmp_path / 'z', times, compression='zstd', chunk_size=4096)
    with open(tmp_path / 'z' / 'z_0.mcap', 'rb') as stream:
        chunks = make_reader(stream).get_summary().chunk_indexes
    assert len(chunks) > 1 and all(c.compression == 'zstd' for c in chunks)
    info = metadata_of(tmp_path / 'z')
    assert (info['compression_format'], info['compression_mode']) == ('', '')  # as rosbag2
    with Reader(tmp_path / 'z') as reader:
        assert [(raw, t) for _, t, raw in reader.messages()] == list(zip(payloads, times,
                                                                         strict=True))
    assert [m.data for m in iter_messages(tmp_path / 'z')] == payloads


def test_empty_bag_has_zero_times_and_counts_and_is_readable(tmp_path):
    with BagWriter(tmp_path / 'empty') as bag:
        bag.add_topic('/uav/imu', IMU)
    info = metadata_of(tmp_path / 'empty')
    assert info['duration'] == {'nanoseconds': 0}
    assert info['starting_time'] == {'nanoseconds_since_epoch': 0}
    assert info['message_count'] == 0
    assert info['topics_with_message_count'][0]['message_count'] == 0
    assert list(iter_messages(tmp_path / 'empty')) == []
    with Reader(tmp_path / 'empty') as reader:
        assert reader.message_count == 0


def test_an_exception_inside_the_with_block_still_leaves_a_complete_bag(tmp_path):
    data = serialize_message(imu_message(0, T0))
    with pytest.raises(RuntimeError), BagWriter(tmp_path / 'crash') as bag:
        bag.add_topic('/uav/imu', IMU)
        bag.write('/uav/imu', data, T0)
        raise RuntimeError('recorder died')
    assert [(m.data, m.log_time_ns) for m in iter_messages(tmp_path / 'crash')] == [(data, T0)]


# --- refusals ---------------------------------------------------------------------------------

def test_writer_refuses_an_existing_directory(tmp_path):
    (tmp_path / 'old').mkdir()
    with pytest.raises(BagError, match='already exists'):
        BagWriter(tmp_path / 'old')
    assert list((tmp_path / 'old').iterdir()) == []


def test_write_to_an_unregistered_topic_raises(tmp_path):
    with BagWriter(tmp_path / 'b') as bag:
        with pytest.raises(BagError, match='/uav/mag'):
            bag.write('/uav/mag', b'\x00\x01\x00\x00', T0)


@pytest.mark.parametrize('type_name, named', [
    ('vaa_msgs/msg/NoSuchType', 'vaa_msgs/msg/NoSuchType'),
    ('no_such_pkg/msg/Imu', 'no_such_pkg'),
    ('not a type', 'not a type'),
])
def test_an_unknown_type_in_add_topic_raises_naming_it(tmp_path, type_name, named):
    with BagWriter(tmp_path / 'b') as bag:
        with pytest.raises(BagError, match=re.escape(named)):
            bag.add_topic('/x', type_name)


def test_registering_a_topic_again_with_another_type_raises_and_the_same_is_a_no_op(tmp_path):
    with BagWriter(tmp_path / 'b') as bag:
        bag.add_topic('/uav/imu', IMU, IMU_QOS)
        bag.add_topic('/uav/imu', 'sensor_msgs/Imu', IMU_QOS)  # same type, short form
        with pytest.raises(BagError, match='/uav/imu'):
            bag.add_topic('/uav/imu', STATE, IMU_QOS)
    with open(tmp_path / 'b' / 'b_0.mcap', 'rb') as stream:
        assert len(make_reader(stream).get_summary().channels) == 1


@pytest.mark.parametrize('args', [
    ('/uav/imu', 'not bytes', T0),
    ('/uav/imu', b'\x00\x01\x00\x00', -1),
    ('/uav/imu', b'\x00\x01\x00\x00', 1.5e18),
    ('/uav/imu', b'\x00\x01\x00\x00', T0, 2**64),
])
def test_write_rejects_non_bytes_and_out_of_range_times(tmp_path, args):
    with BagWriter(tmp_path / 'b') as bag:
        bag.add_topic('/uav/imu', IMU)
        with pytest.raises(BagError):
            bag.write(*args)


def test_write_after_close_raises(tmp_path):
    bag = BagWriter(tmp_path / 'b')
    bag.add_topic('/uav/imu', IMU)
    bag.close()
    bag.close()  # a second close does nothing
    with pytest.raises(BagError, match='closed'):
        bag.write('/uav/imu', b'\x00\x01\x00\x00', T0)


@pytest.mark.parametrize('kwargs', [
    {'reliability': 'reliable_ish'}, {'history': 'KEEP_LAST'}, {'depth': -1},
    {'durability': 'transient'}, {'deadline_ns': 2**63},
])
def test_qos_profile_rejects_values_rosbag2_cannot_record(kwargs):
    with pytest.raises(BagError):
        QosProfile(**kwargs)


def test_writer_rejects_an_unknown_compression(tmp_path):
    with pytest.raises(BagError, match='lz5'):
        BagWriter(tmp_path / 'b', compression='lz5')
    assert not (tmp_path / 'b').exists()


# --- reader helper ----------------------------------------------------------------------------

def test_iter_messages_returns_everything_in_log_time_order(tmp_path, recorded):
    times = [T0 + d for d in (5, 1, 4, 2, 3, 0)]  # written out of order
    payloads = write_imu_bag(tmp_path / 'shuffled', times, chunk_size=600)
    got = list(iter_messages(tmp_path / 'shuffled'))
    assert [m.log_time_ns for m in got] == sorted(times)
    assert [m.data for m in got] == [p for _, p in sorted(zip(times, payloads, strict=True))]
    assert all(m.publish_time_ns == m.log_time_ns for m in got)

    bag_dir, written = recorded
    assert list(iter_messages(bag_dir)) == [
        (topic, msgtype, data, log, pub) for topic, msgtype, _, data, log, pub in written]


def two_file_bag(tmp_path, first_times, second_times) -> tuple[list[bytes], list[bytes]]:
    """Bag ``tmp_path/a`` of two MCAP files (the second listed after the first); payloads."""
    first = write_imu_bag(tmp_path / 'a', first_times)
    second = write_imu_bag(tmp_path / 'b', second_times)
    shutil.move(tmp_path / 'b' / 'b_0.mcap', tmp_path / 'a' / 'a_1.mcap')
    meta_path = tmp_path / 'a' / 'metadata.yaml'
    meta = yaml.safe_load(meta_path.read_text(encoding='utf-8'))
    meta['rosbag2_bagfile_information']['relative_file_paths'].append('a_1.mcap')
    meta_path.write_text(yaml.safe_dump(meta, sort_keys=False), encoding='utf-8')
    return first, second


def test_iter_messages_merges_the_files_listed_in_metadata(tmp_path):
    first, second = two_file_bag(tmp_path, [T0 + 0, T0 + 20], [T0 + 10, T0 + 30])
    got = list(iter_messages(tmp_path / 'a'))
    assert [m.log_time_ns - T0 for m in got] == [0, 10, 20, 30]
    assert [m.data for m in got] == [first[0], second[0], first[1], second[1]]


def test_iter_messages_out_of_order_yields_the_same_messages_file_by_file(tmp_path):
    first, second = two_file_bag(tmp_path, [T0 + 20, T0 + 0], [T0 + 10, T0 + 30])
    stored = list(iter_messages(tmp_path / 'a', in_order=False))
    assert [m.log_time_ns - T0 for m in stored] == [20, 0, 10, 30]      # as written
    assert [m.data for m in stored] == [*first, *second]
    assert sorted(stored, key=lambda m: m.log_time_ns) == list(iter_messages(tmp_path / 'a'))


def test_iter_messages_raises_on_a_missing_directory(tmp_path):
    with pytest.raises(BagError, match='does not exist'):
        iter_messages(tmp_path / 'nothing')


def test_iter_messages_raises_on_a_missing_metadata_file(tmp_path):
    write_imu_bag(tmp_path / 'b', [T0])
    (tmp_path / 'b' / 'metadata.yaml').unlink()
    with pytest.raises(BagError, match='metadata.yaml'):
        iter_messages(tmp_path / 'b')


def test_iter_messages_raises_on_a_listed_file_that_is_missing(tmp_path):
    write_imu_bag(tmp_path / 'b', [T0])
    (tmp_path / 'b' / 'b_0.mcap').unlink()
    with pytest.raises(BagError, match='b_0.mcap'):
        iter_messages(tmp_path / 'b')


@pytest.mark.parametrize('damage', ['ten random bytes', 'first half only', 'footer cut off'])
def test_iter_messages_raises_on_a_truncated_mcap_file(tmp_path, damage):
    write_imu_bag(tmp_path / 'b', [T0 + k * 1_000_000 for k in range(20)])
    path = tmp_path / 'b' / 'b_0.mcap'
    data = path.read_bytes()
    path.write_bytes({'ten random bytes': os.urandom(10), 'first half only': data[:len(data) // 2],
                      'footer cut off': data[:-30]}[damage])
    with pytest.raises(BagError, match='b_0.mcap') as excinfo:
        list(iter_messages(tmp_path / 'b'))
    assert '\n' not in str(excinfo.value)


# --- definitions and hashes -------------------------------------------------------------------

def test_message_definition_of_pose_stamped_has_each_dependency_block_once():
    text = message_definition('geometry_msgs/msg/PoseStamped')
    headers = re.findall(r'^MSG: (.*)$', text, flags=re.MULTILINE)
    assert headers == ['geometry_msgs/Pose', 'geometry_msgs/Point', 'geometry_msgs/Quaternion',
                       'std_msgs/Header', 'builtin_interfaces/Time']  # sorted, depth first
    assert text.count('\n' + '=' * 80 + '\nMSG: ') == 5


def test_message_definition_starts_with_the_msg_file_verbatim():
    share = Path(get_package_share_directory('vaa_msgs')) / 'msg'
    own = (share / 'EstimatorState.msg').read_bytes().decode('utf-8')
    text = message_definition(STATE)
    assert text.startswith(own + '\n' + '=' * 80 + '\nMSG: geometry_msgs/Quaternion\n')
    assert re.findall(r'^MSG: (.*)$', text, flags=re.MULTILINE) == [
        'geometry_msgs/Quaternion', 'geometry_msgs/Vector3', 'std_msgs/Header',
        'builtin_interfaces/Time']
    assert message_definition('vaa_msgs/EstimatorState') == text


def test_message_definition_of_a_type_without_dependencies_is_its_file():
    share = Path(get_package_share_directory('builtin_interfaces')) / 'msg'
    assert message_definition('builtin_interfaces/msg/Time') == (
        share / 'Time.msg').read_bytes().decode('utf-8')


def test_type_hash_is_the_one_in_the_generated_json():
    share = Path(get_package_share_directory('sensor_msgs')) / 'msg'
    hashes = json.loads((share / 'Imu.json').read_text(encoding='utf-8'))['type_hashes']
    expected = next(h['hash_string'] for h in hashes if h['type_name'] == IMU)
    assert type_hash(IMU) == expected
    assert RIHS01.match(type_hash(STATE))
    assert type_hash(STATE) != type_hash(IMU)


def test_type_hash_of_an_unknown_type_raises_naming_it():
    with pytest.raises(BagError, match='sensor_msgs/msg/Nope'):
        type_hash('sensor_msgs/msg/Nope')


@pytest.mark.parametrize('compression', [None, 'zstd'])
def test_mcap_file_passes_the_mcap_readers_crc_summary_and_record_checks(tmp_path, compression):
    from mcap.reader import make_reader
    from mcap.records import DataEnd, Footer, Message, MessageIndex
    from mcap.stream_reader import StreamReader

    bag = tmp_path / 'crc'
    with BagWriter(bag, compression=compression, chunk_size=4096) as writer:
        writer.add_topic('/a', 'std_msgs/msg/String')
        writer.add_topic('/b', 'std_msgs/msg/String')
        for i in range(500):
            writer.write('/a' if i % 3 else '/b', b'\x00\x01\x00\x00' + bytes([i % 256]) * 40,
                         1_000_000 + i * 1000)
    path = bag / 'crc_0.mcap'
    with open(path, 'rb') as stream:
        reader = make_reader(stream, validate_crcs=True)
        summary = reader.get_summary()
        assert summary.statistics.message_count == 500
        assert summary.statistics.channel_message_counts == {1: 333, 2: 167}
        assert len(summary.chunk_indexes) > 5
        times = [m.log_time for _, _, m in reader.iter_messages(log_time_order=True)]
        assert times == sorted(times) and len(times) == 500
    with open(path, 'rb') as stream:
        kinds = {type(r) for r in StreamReader(stream, validate_crcs=True).records}
    assert {Message, MessageIndex, DataEnd, Footer} <= kinds    # chunks are opened
