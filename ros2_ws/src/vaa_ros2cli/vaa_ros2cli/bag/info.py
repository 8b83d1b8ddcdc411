"""``ros2 bag info``: the summary of a bag in the layout of rosbag2 on Jazzy. Pure: no ROS.

The layout (rosbag2_py ``format_bag_meta_data``, Jazzy)::

    <empty line>
    Files:             name_0.mcap
                       name_1.mcap
    Bag size:          16.1 KiB
    Storage id:        mcap
    ROS Distro:        jazzy
    Duration:          9.500000000s
    Start:             Mar  5 2024 10:52:23.123456789 (1709635943.123456789)
    End:               Mar  5 2024 10:52:32.623456789 (1709635952.623456789)
    Messages:          20
    Topic information: Topic: /a | Type: pkg/msg/T | Count: 10 | Serialization Format: cdr
                       Topic: /b | ...
    Service:           0
    Service information:

Labels are padded to 19 columns; times are local; the fraction has 9
digits; sizes use 1024-based units with one decimal (bytes with none);
topics are sorted by name (``--sort`` picks type or count); service event
topics (``/..../_service_event`` of a ``pkg/srv/X_Event`` type) are listed as
services, not topics, and their messages are not counted in ``Messages:``.
"""

from __future__ import annotations

import time
from collections.abc import Mapping
from typing import Any

_INDENT = 19
_UNITS = ('B', 'KiB', 'MiB', 'GiB', 'TiB')
SORT_KEYS = ('name', 'type', 'count')


def format_size(size: int) -> str:
    """Format a size the way rosbag2 does: ``512 B``, ``16.1 KiB``, ``2.0 GiB``.

    Args:
        size: Size [bytes].

    Returns:
        The size in the largest 1024-based unit (up to TiB) not below 1.
    """
    value = float(size)
    index = 0
    while value >= 1024 and index < len(_UNITS) - 1:
        value /= 1024
        index += 1
    return f'{value:.0f} B' if index == 0 else f'{value:.1f} {_UNITS[index]}'


def format_duration(ns: int) -> str:
    """Format a duration as seconds with nine decimals: ``9.500000000s``.

    Args:
        ns: Duration [ns].

    Returns:
        The text.
    """
    sec, frac = divmod(ns, 1_000_000_000)
    return f'{sec}.{frac:09d}s'


def format_time_point(ns: int, utc: bool = False) -> str:
    """Format a time as rosbag2 does: ``Mar  5 2024 10:52:23.123456789 (1709635943.123456789)``.

    Args:
        ns: Time [ns since the Unix epoch].
        utc: Use UTC instead of the local time zone.

    Returns:
        The text (``%b %e %Y %H:%M:%S`` then the nanoseconds, then the epoch time).
    """
    sec, frac = divmod(ns, 1_000_000_000)
    parts = time.gmtime(sec) if utc else time.localtime(sec)
    date = time.strftime('%b %d %Y', parts)
    day = date[4:6]
    date = date[:4] + (' ' + day[1] if day[0] == '0' else day) + date[6:]  # %e: space-padded
    return f'{date} {time.strftime("%H:%M:%S", parts)}.{frac:09d} ({sec}.{frac:09d})'


def is_service_event_topic(name: str, type_name: str) -> bool:
    """Whether a topic carries service introspection events (rosbag2's rule)."""
    if not name.endswith('/_service_event'):
        return False
    package, _, rest = type_name.partition('/')
    kind, _, base = rest.partition('/')
    return bool(package) and kind == 'srv' and base.endswith('_Event')


def _sorted(entries: list[dict[str, Any]], sort: str) -> list[dict[str, Any]]:
    if sort not in SORT_KEYS:
        raise ValueError(f'sort must be one of {", ".join(SORT_KEYS)}, got {sort!r}')
    if sort == 'name':
        return sorted(entries, key=lambda e: e['topic_metadata']['name'])
    if sort == 'type':
        return sorted(entries, key=lambda e: e['topic_metadata']['type'])
    return sorted(entries, key=lambda e: e['message_count'])


def format_info(info: Mapping[str, Any], bag_size: int,
                topic_sizes: Mapping[str, int] | None = None, sort: str = 'name',
                utc: bool = False) -> str:
    """Format a bag's metadata as ``ros2 bag info`` prints it.

    Args:
        info: The ``rosbag2_bagfile_information`` mapping (metadata.yaml, version 9).
        bag_size: Total size of the bag's files [bytes].
        topic_sizes: Per-topic serialized bytes; when given (``--verbose``) each
            topic line gets ``Size Contribution: ...``.
        sort: Order of the topic lines: ``name``, ``type`` or ``count``.
        utc: Print times in UTC instead of the local time zone.

    Returns:
        The text, starting with an empty line and ending with ``Service information: ``
        (no newline when there are no services, as rosbag2).
    """
    start = int(info['starting_time']['nanoseconds_since_epoch'])
    duration = int(info['duration']['nanoseconds'])
    entries = list(info.get('topics_with_message_count') or [])
    services = [e for e in entries if is_service_event_topic(e['topic_metadata']['name'],
                                                            e['topic_metadata']['type'])]
    topics = [e for e in entries if e not in services]
    service_messages = sum(int(e['message_count']) for e in services)
    pad = ' ' * _INDENT
    lines = ['']
    files = list(info.get('relative_file_paths') or [])
    lines.append('Files:             ' + (files[0] if files else ''))
    lines.extend(pad + name for name in files[1:])
    lines.append('Bag size:          ' + format_size(bag_size))
    lines.append('Storage id:        ' + str(info.get('storage_identifier', '')))
    lines.append('ROS Distro:        ' + (str(info.get('ros_distro') or '') or 'unknown'))
    lines.append('Duration:          ' + format_duration(duration))
    lines.append('Start:             ' + format_time_point(start, utc))
    lines.append('End:               ' + format_time_point(start + duration, utc))
    lines.append('Messages:          ' + str(int(info.get('message_count', 0)) - service_messages))

    def topic_line(entry: Mapping[str, Any]) -> str:
        meta = entry['topic_metadata']
        size = ''
        if topic_sizes is not None:
            size = f'Size Contribution: {format_size(topic_sizes.get(meta["name"], 0))} | '
        return (f'Topic: {meta["name"]} | Type: {meta["type"]} | '
                f'Count: {entry["message_count"]} | {size}'
                f'Serialization Format: {meta.get("serialization_format", "cdr")}')

    ordered = _sorted(topics, sort)
    if ordered:
        lines.append('Topic information: ' + topic_line(ordered[0]))
        lines.extend(pad + topic_line(e) for e in ordered[1:])
    else:
        lines.append('Topic information: ')
    lines.append(f'Service:           {len(services)}')
    text = '\n'.join(lines) + '\n' + 'Service information: '
    service_lines = []
    for entry in _sorted(services, sort):
        meta = entry['topic_metadata']
        name = meta['name'][:-len('/_service_event')]
        type_name = meta['type'][:-len('_Event')]
        size = ''
        if topic_sizes is not None:
            size = f'Size Contribution: {format_size(topic_sizes.get(meta["name"], 0))} | '
        service_lines.append(f'Service: {name} | Type: {type_name} | Event Count: '
                             f'{entry["message_count"]} | {size}Serialization Format: '
                             f'{meta.get("serialization_format", "cdr")}')
    if service_lines:
        text += service_lines[0] + '\n' + ''.join(
            ' ' * (_INDENT + 2) + line + '\n' for line in service_lines[1:])
    return text


def format_topic_names(info: Mapping[str, Any], sort: str = 'name') -> str:
    """``ros2 bag info --topic-name``: one topic name per line (service events left out).

    Args:
        info: The ``rosbag2_bagfile_information`` mapping.
        sort: ``name``, ``type`` or ``count``.

    Returns:
        The names, each followed by a newline.
    """
    entries = [e for e in info.get('topics_with_message_count') or []
               if not is_service_event_topic(e['topic_metadata']['name'],
                                             e['topic_metadata']['type'])]
    return ''.join(e['topic_metadata']['name'] + '\n' for e in _sorted(entries, sort))
