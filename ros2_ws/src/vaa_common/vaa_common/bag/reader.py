"""Read the messages of a rosbag2 bag directory (MCAP storage) as raw CDR bytes.

A small helper for tools and tests: it reads ``metadata.yaml`` for the list
of MCAP files and yields every message of all of them in log-time order,
using the ``mcap`` package. Times are integer nanoseconds.
"""

from __future__ import annotations

import contextlib
import heapq
import os
from collections.abc import Iterator
from pathlib import Path
from typing import Any, NamedTuple

import yaml
from mcap.reader import make_reader

from vaa_common.bag.errors import BagError


class BagMessage(NamedTuple):
    """One recorded message (a plain tuple, in this field order)."""

    topic: str
    """Topic name, e.g. ``/uav/imu``."""
    type: str
    """Message type, ``pkg/msg/Type``."""
    data: bytes
    """Serialized CDR bytes, encapsulation header included."""
    log_time_ns: int
    """Receive time [ns]."""
    publish_time_ns: int
    """Send time [ns]."""


def _load_metadata(bag_dir: Path) -> dict[str, Any]:
    """Return the ``rosbag2_bagfile_information`` mapping of a bag, or raise BagError."""
    if not bag_dir.is_dir():
        raise BagError(f'{bag_dir} is not a bag directory (it does not exist)')
    path = bag_dir / 'metadata.yaml'
    if not path.is_file():
        raise BagError(f'{bag_dir} has no metadata.yaml')
    try:
        info = yaml.safe_load(path.read_text(encoding='utf-8'))['rosbag2_bagfile_information']
    except (OSError, UnicodeDecodeError, yaml.YAMLError, TypeError, KeyError) as exc:
        raise BagError(f'{path} is not rosbag2 metadata: {type(exc).__name__}') from None
    if not isinstance(info, dict):
        raise BagError(f'{path} is not rosbag2 metadata')
    storage = info.get('storage_identifier')
    if storage != 'mcap':
        raise BagError(f'{bag_dir}: storage {storage!r} is not supported (only mcap)')
    return info


def _reason(exc: Exception) -> str:
    """One-line text of an exception, its type name when it has no message."""
    text = ' '.join(str(exc).split())
    return text or type(exc).__name__


def _file_messages(path: Path, types: dict[str, str]) -> Iterator[BagMessage]:
    """Yield the messages of one MCAP file in log-time order; raise BagError if damaged."""
    with open(path, 'rb') as stream:
        try:
            records = make_reader(stream).iter_messages(log_time_order=True)
        except Exception as exc:  # mcap raises many types for damaged data
            raise BagError(f'{path} is not a readable MCAP file: {_reason(exc)}') from None
        while True:
            try:
                schema, channel, message = next(records)
            except StopIteration:
                return
            except Exception as exc:  # McapError, OSError, struct.error, zstd errors, ...
                raise BagError(f'{path} is corrupt or truncated: {_reason(exc)}') from None
            type_name = schema.name if schema is not None else types.get(channel.topic, '')
            yield BagMessage(channel.topic, type_name, message.data, message.log_time,
                             message.publish_time)


def iter_messages(bag_dir: str | os.PathLike[str]) -> Iterator[BagMessage]:
    """Iterate over every message of a bag, in log-time order across all its files.

    The directory and ``metadata.yaml`` are checked at once; a damaged MCAP
    file raises while iterating.

    Args:
        bag_dir: The bag directory (holding ``metadata.yaml``).

    Returns:
        An iterator of ``(topic, type, cdr_bytes, log_time_ns, publish_time_ns)``
        tuples (:class:`BagMessage`).

    Raises:
        BagError: With a one-line reason, if the directory or ``metadata.yaml``
            is missing or invalid, a listed file is missing, or (while iterating)
            a file is corrupt.
    """
    bag_dir = Path(bag_dir)
    info = _load_metadata(bag_dir)
    names = info.get('relative_file_paths')
    if not isinstance(names, list) or not all(isinstance(n, str) for n in names):
        raise BagError(f'{bag_dir}/metadata.yaml has no relative_file_paths list')
    paths = [bag_dir / name for name in names]
    for path in paths:
        if not path.is_file():
            raise BagError(f'{path} is listed in metadata.yaml but does not exist')
    types: dict[str, str] = {}
    with contextlib.suppress(KeyError, TypeError):
        for entry in info.get('topics_with_message_count') or []:
            types[entry['topic_metadata']['name']] = entry['topic_metadata']['type']
    return heapq.merge(*(_file_messages(p, types) for p in paths),
                       key=lambda m: m.log_time_ns)
