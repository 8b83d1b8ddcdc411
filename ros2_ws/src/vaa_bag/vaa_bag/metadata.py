"""``metadata.yaml`` of a rosbag2 bag (version 9, Jazzy): build, write atomically, read back.

One place for the layout, used by :class:`~vaa_bag.writer.BagWriter`,
by repair tools that regenerate the file from the MCAP data, and by readers.
Times are integer nanoseconds since the Unix epoch.
"""

from __future__ import annotations

import os
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import yaml

from vaa_bag.errors import BagError

#: metadata.yaml version written (Jazzy).
METADATA_VERSION = 9
#: File name of the metadata inside a bag directory.
METADATA_FILE = 'metadata.yaml'


@dataclass
class TopicStats:
    """One topic as listed in ``topics_with_message_count``.

    Attributes:
        name: Topic name, e.g. ``/uav/imu``.
        type_name: ``pkg/msg/Type``.
        offered_qos_profiles: The v9 list of offered profiles (mappings), possibly empty.
        type_hash: RIHS01 type description hash ('' when unknown).
        message_count: Messages of this topic in the whole bag.
    """

    name: str
    type_name: str
    offered_qos_profiles: list[dict[str, Any]]
    type_hash: str
    message_count: int = 0


@dataclass
class FileStats:
    """One storage file as listed in ``files``.

    Attributes:
        path: File name relative to the bag directory.
        start_ns: Earliest log time in the file [ns] (meaningless when ``message_count`` is 0).
        end_ns: Latest log time in the file [ns].
        message_count: Messages in the file.
    """

    path: str
    start_ns: int = 0
    end_ns: int = 0
    message_count: int = 0

    def add(self, log_ns: int) -> None:
        """Account for one message logged at ``log_ns``."""
        if self.message_count == 0:
            self.start_ns = self.end_ns = log_ns
        elif log_ns < self.start_ns:
            self.start_ns = log_ns
        elif log_ns > self.end_ns:
            self.end_ns = log_ns
        self.message_count += 1


def build_metadata(topics: list[TopicStats], files: list[FileStats],
                   compression_format: str = '', compression_mode: str = '',
                   custom_data: dict[str, str] | None = None) -> dict[str, Any]:
    """Return the ``metadata.yaml`` content of a bag.

    Args:
        topics: Every topic of the bag, in the order to list them.
        files: Every storage file, in playback order.
        compression_format: ``''`` or ``'zstd'`` (rosbag2 file/message compression).
        compression_mode: ``''``, ``'FILE'`` or ``'MESSAGE'``.
        custom_data: rosbag2's free ``custom_data`` mapping (``None`` = none).

    Returns:
        ``{'rosbag2_bagfile_information': {...}}`` in version 9 layout; times
        are 0 when no message was written.
    """
    used = [f for f in files if f.message_count]
    count = sum(f.message_count for f in files)
    start = min((f.start_ns for f in used), default=0)
    end = max((f.end_ns for f in used), default=0)
    return {'rosbag2_bagfile_information': {
        'version': METADATA_VERSION,
        'storage_identifier': 'mcap',
        'duration': {'nanoseconds': end - start},
        'starting_time': {'nanoseconds_since_epoch': start},
        'message_count': count,
        'topics_with_message_count': [{
            'topic_metadata': {
                'name': t.name,
                'type': t.type_name,
                'serialization_format': 'cdr',
                'offered_qos_profiles': t.offered_qos_profiles,
                'type_description_hash': t.type_hash,
            },
            'message_count': t.message_count,
        } for t in topics],
        'compression_format': compression_format,
        'compression_mode': compression_mode,
        'relative_file_paths': [f.path for f in files],
        'files': [{
            'path': f.path,
            'starting_time': {'nanoseconds_since_epoch': f.start_ns if f.message_count else 0},
            'duration': {'nanoseconds': f.end_ns - f.start_ns if f.message_count else 0},
            'message_count': f.message_count,
        } for f in files],
        'custom_data': dict(custom_data) if custom_data else None,
        'ros_distro': 'jazzy',
    }}


def write_metadata(bag_dir: str | os.PathLike[str], metadata: dict[str, Any]) -> Path:
    """Write ``metadata.yaml`` atomically (a partial file, then a rename).

    Args:
        bag_dir: The bag directory.
        metadata: What :func:`build_metadata` returns.

    Returns:
        The path written.
    """
    target = Path(bag_dir) / METADATA_FILE
    partial = target.with_suffix('.yaml.partial')
    partial.write_text(yaml.safe_dump(metadata, sort_keys=False), encoding='utf-8')
    partial.replace(target)
    return target


def read_metadata(bag_dir: str | os.PathLike[str]) -> dict[str, Any]:
    """Return the ``rosbag2_bagfile_information`` mapping of a bag directory.

    Args:
        bag_dir: The bag directory.

    Returns:
        The mapping, with ``storage_identifier`` ``mcap`` and a list of file names.

    Raises:
        BagError: If the directory or its metadata is missing, unreadable, not
            rosbag2 metadata, or for another storage than MCAP.
    """
    bag_dir = Path(bag_dir)
    if not bag_dir.is_dir():
        raise BagError(f'{bag_dir} is not a bag directory (it does not exist)')
    path = bag_dir / METADATA_FILE
    if not path.is_file():
        raise BagError(f'{bag_dir} has no metadata.yaml (run `vaa bag repair {bag_dir}` '
                       'to regenerate it)')
    try:
        info = yaml.safe_load(path.read_text(encoding='utf-8'))['rosbag2_bagfile_information']
    except (OSError, UnicodeDecodeError, yaml.YAMLError, TypeError, KeyError) as exc:
        raise BagError(f'{path} is not rosbag2 metadata: {type(exc).__name__}') from None
    if not isinstance(info, dict):
        raise BagError(f'{path} is not rosbag2 metadata')
    storage = info.get('storage_identifier')
    if storage != 'mcap':
        raise BagError(f'{bag_dir}: storage {storage!r} is not supported (only mcap)')
    names = info.get('relative_file_paths')
    if not isinstance(names, list) or not all(isinstance(n, str) for n in names):
        raise BagError(f'{path} has no relative_file_paths list')
    return info
