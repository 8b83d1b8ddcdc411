"""`ros2 bag info` prints a bag's summary in rosbag2's Jazzy layout."""

from __future__ import annotations

import pytest

from vaa_ros2cli.bag.info import (
    format_duration,
    format_info,
    format_size,
    format_time_point,
    format_topic_names,
    is_service_event_topic,
)

START = 1_709_635_943_123_456_789     # 2024-03-05 10:52:23.123456789 UTC


def entry(name: str, type_name: str, count: int) -> dict:
    return {'topic_metadata': {'name': name, 'type': type_name, 'serialization_format': 'cdr',
                               'offered_qos_profiles': [], 'type_description_hash': ''},
            'message_count': count}


def metadata(topics: list[dict], files: list[str] | None = None) -> dict:
    return {'version': 9, 'storage_identifier': 'mcap', 'ros_distro': 'jazzy',
            'starting_time': {'nanoseconds_since_epoch': START},
            'duration': {'nanoseconds': 9_500_000_000},
            'message_count': sum(t['message_count'] for t in topics),
            'topics_with_message_count': topics,
            'relative_file_paths': files if files is not None else ['flight_0.mcap']}


def test_the_summary_has_rosbag2s_labels_padding_and_topic_lines():
    info = metadata([entry('/uav/mag', 'sensor_msgs/msg/MagneticField', 713),
                     entry('/uav/imu', 'sensor_msgs/msg/Imu', 1900)],
                    ['flight_0.mcap', 'flight_1.mcap'])
    text = format_info(info, 16_486, utc=True)
    assert text == (
        '\n'
        'Files:             flight_0.mcap\n'
        '                   flight_1.mcap\n'
        'Bag size:          16.1 KiB\n'
        'Storage id:        mcap\n'
        'ROS Distro:        jazzy\n'
        'Duration:          9.500000000s\n'
        'Start:             Mar  5 2024 10:52:23.123456789 (1709635943.123456789)\n'
        'End:               Mar  5 2024 10:52:32.623456789 (1709635952.623456789)\n'
        'Messages:          2613\n'
        'Topic information: Topic: /uav/imu | Type: sensor_msgs/msg/Imu | Count: 1900 | '
        'Serialization Format: cdr\n'
        '                   Topic: /uav/mag | Type: sensor_msgs/msg/MagneticField | Count: 713 '
        '| Serialization Format: cdr\n'
        'Service:           0\n'
        'Service information: ')


def test_verbose_adds_the_size_contribution_and_sort_orders_by_count():
    info = metadata([entry('/a', 'std_msgs/msg/String', 5), entry('/b', 'std_msgs/msg/Bool', 2)])
    text = format_info(info, 100, topic_sizes={'/a': 2048, '/b': 10}, sort='count', utc=True)
    lines = text.splitlines()
    first = next(i for i, line in enumerate(lines) if line.startswith('Topic information'))
    assert lines[first] == ('Topic information: Topic: /b | Type: std_msgs/msg/Bool | Count: 2 '
                            '| Size Contribution: 10 B | Serialization Format: cdr')
    assert 'Count: 5 | Size Contribution: 2.0 KiB |' in lines[first + 1]
    assert format_info(info, 1, sort='type', utc=True).index('/b') < format_info(
        info, 1, sort='type', utc=True).index('/a')


def test_service_event_topics_are_listed_as_services_and_not_counted_as_messages():
    info = metadata([entry('/chatter', 'std_msgs/msg/String', 4),
                     entry('/add/_service_event', 'example_interfaces/srv/AddTwoInts_Event', 6)])
    text = format_info(info, 10, utc=True)
    assert 'Messages:          4\n' in text
    assert '_service_event' not in text
    assert text.endswith('Service:           1\nService information: Service: /add | Type: '
                         'example_interfaces/srv/AddTwoInts | Event Count: 6 | Serialization '
                         'Format: cdr\n')
    assert is_service_event_topic('/add/_service_event', 'pkg/srv/X_Event')
    assert not is_service_event_topic('/add/_service_event', 'pkg/msg/X')


def test_an_empty_bag_has_an_empty_topic_line_and_zero_times():
    info = metadata([])
    info['starting_time'] = {'nanoseconds_since_epoch': 0}
    info['duration'] = {'nanoseconds': 0}
    text = format_info(info, 0, utc=True)
    assert 'Topic information: \nService:           0\n' in text
    assert 'Duration:          0.000000000s\n' in text
    assert 'Start:             Jan  1 1970 00:00:00.000000000 (0.000000000)\n' in text
    assert 'Bag size:          0 B\n' in text


@pytest.mark.parametrize('size, text', [
    (0, '0 B'), (1023, '1023 B'), (1024, '1.0 KiB'), (16_486, '16.1 KiB'),
    (5 * 2**20 + 2**19, '5.5 MiB'), (3 * 2**40, '3.0 TiB'), (2**52, '4096.0 TiB'),
])
def test_sizes_use_1024_based_units_with_one_decimal(size, text):
    assert format_size(size) == text


def test_durations_and_times_keep_nine_decimals_and_pad_the_day_with_a_space():
    assert format_duration(1_000_000_007) == '1.000000007s'
    assert format_time_point(1_700_000_000_000_000_001, utc=True) == (
        'Nov 14 2023 22:13:20.000000001 (1700000000.000000001)')


def test_topic_names_are_printed_one_per_line_sorted():
    info = metadata([entry('/z', 'std_msgs/msg/String', 1), entry('/a', 'std_msgs/msg/String', 9)])
    assert format_topic_names(info) == '/a\n/z\n'
    assert format_topic_names(info, sort='count') == '/z\n/a\n'
