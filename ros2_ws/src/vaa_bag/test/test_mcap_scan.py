"""The fast stored-order MCAP scan reads exactly what the ``mcap`` package reads."""

from __future__ import annotations

import io
from pathlib import Path

import pytest
from mcap.reader import make_reader
from mcap.writer import CompressionType, Writer

from vaa_bag import BagError, BagWriter
from vaa_bag.mcap_scan import McapScanError, UnsupportedChunkError, scan_messages
from vaa_bag.reader import iter_messages

T0 = 1_791_340_443_504_644_767   # [ns]
TOPICS = {'/uav/imu': 'sensor_msgs/msg/Imu', '/uav/mag': 'sensor_msgs/msg/MagneticField',
          '/uav/esc': 'vaa_msgs/msg/EscStatus'}


def payload(k: int) -> bytes:
    return b'\x00\x01\x00\x00' + k.to_bytes(4, 'little') * (1 + k % 7)


def write_ours(bag: Path, compression: str | None, chunk_size: int = 4096) -> None:
    """Three topics, 300 messages, small chunks (so there are many), one time out of order."""
    with BagWriter(bag, compression=compression, chunk_size=chunk_size) as writer:
        for topic, type_name in TOPICS.items():
            writer.add_topic(topic, type_name)
        for k in range(300):
            topic = list(TOPICS)[k % 3]
            writer.write(topic, payload(k), T0 + (k if k != 150 else 10) * 1_000_000,
                         T0 + k * 1_000_000 - 7)


def write_foreign(path: Path, compression: CompressionType, chunking: bool) -> None:
    """The same kind of data written by the mcap package's own writer."""
    with open(path, 'wb') as stream:
        writer = Writer(stream, compression=compression, use_chunking=chunking, chunk_size=2048)
        writer.start(profile='ros2', library='test')
        ids = {}
        for topic, type_name in TOPICS.items():
            schema = writer.register_schema(type_name, 'ros2msg', b'')
            ids[topic] = writer.register_channel(topic, 'cdr', schema)
        for k in range(200):
            topic = list(TOPICS)[k % 3]
            writer.add_message(ids[topic], T0 + k * 1_000, payload(k), T0 + k * 1_000 - 3,
                               sequence=k)
        writer.finish()


def library_messages(path: Path, **filters) -> list[tuple]:
    with open(path, 'rb') as stream:
        return [(c.topic, s.name, bytes(m.data), m.log_time, m.publish_time) for s, c, m in
                make_reader(stream).iter_messages(log_time_order=False, **filters)]


def scanned(path: Path, **filters) -> list[tuple]:
    with open(path, 'rb') as stream:
        return [(t, ty, bytes(d), log, pub) for t, ty, d, log, pub in
                scan_messages(stream, **filters)]


@pytest.mark.parametrize('compression', [None, 'zstd'])
def test_the_scan_of_our_bags_equals_the_mcap_packages_stored_order_read(tmp_path, compression):
    write_ours(tmp_path / 'b', compression)
    path = tmp_path / 'b' / 'b_0.mcap'
    expected = library_messages(path)
    assert len(expected) == 300
    assert scanned(path) == expected
    assert [tuple(m) for m in iter_messages(tmp_path / 'b', in_order=False)] == expected


def test_topic_and_time_filters_match_the_mcap_packages(tmp_path):
    write_ours(tmp_path / 'b', None)
    path = tmp_path / 'b' / 'b_0.mcap'
    start, end = T0 + 40_000_000, T0 + 160_000_000
    expected = library_messages(path, topics=['/uav/mag'], starting_at=start, ending_before=end)
    assert 0 < len(expected) < 100
    assert scanned(path, topics=['/uav/mag'], start_ns=start, end_ns=end) == expected


@pytest.mark.parametrize('chunking', [True, False])
def test_files_of_the_mcap_packages_writer_scan_alike(tmp_path, chunking):
    path = tmp_path / 'f.mcap'
    write_foreign(path, CompressionType.ZSTD, chunking)
    assert scanned(path) == library_messages(path)


def test_an_lz4_file_is_read_in_full_by_the_mcap_package_instead(tmp_path):
    path = tmp_path / 'f.mcap'
    write_foreign(path, CompressionType.LZ4, True)
    with open(path, 'rb') as stream, pytest.raises(UnsupportedChunkError, match='lz4'):
        list(scan_messages(stream))
    expected = library_messages(path)
    assert len(expected) == 200
    assert [tuple(m) for m in iter_messages(path, in_order=False)] == expected


@pytest.mark.parametrize('keep', [0.3, 0.6])
def test_a_truncated_file_raises_a_one_line_bag_error_after_what_it_holds(tmp_path, keep):
    write_ours(tmp_path / 'b', None, chunk_size=1024)
    path = tmp_path / 'b' / 'b_0.mcap'
    complete = scanned(path)
    data = path.read_bytes()
    path.write_bytes(data[:int(len(data) * keep)])
    got = []
    with pytest.raises(BagError, match='corrupt or truncated') as excinfo:
        for message in iter_messages(tmp_path / 'b', in_order=False):
            got.append(tuple(message))
    assert '\n' not in str(excinfo.value)
    assert 0 < len(got) < len(complete)
    assert got == complete[:len(got)]            # what came before the damage, unchanged


def test_data_that_is_not_mcap_is_refused():
    with pytest.raises(McapScanError, match='magic'):
        list(scan_messages(io.BytesIO(b'not an mcap file at all')))
