"""What a bag holds, for ``ros2 bag info`` and ``ros2 bag play``: metadata, files, sizes.

A bag is a directory with ``metadata.yaml`` (read as is), or a single
``.mcap`` file, whose metadata is built from its MCAP summary (Statistics,
Channels, Schemas), as rosbag2 does for ``ros2 bag info file.mcap``.
"""

from __future__ import annotations

import os
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import yaml
from mcap.reader import make_reader

from vaa_bag.errors import BagError
from vaa_bag.metadata import FileStats, TopicStats, build_metadata, read_metadata
from vaa_bag.reader import bag_files, iter_messages, open_mcap


@dataclass
class BagSummary:
    """A bag's metadata and where its data is.

    Attributes:
        path: The bag as given (directory or file).
        files: Its storage files, in order.
        info: The ``rosbag2_bagfile_information`` mapping (version 9 layout).
        bag_size: Total size of the storage files [bytes].
    """

    path: Path
    files: list[Path]
    info: dict[str, Any]
    bag_size: int

    def topics(self) -> list[dict[str, Any]]:
        """Return the ``topics_with_message_count`` entries (empty list if none)."""
        return list(self.info.get('topics_with_message_count') or [])


def _qos_list(text: str | None) -> list[dict[str, Any]]:
    if not text:
        return []
    try:
        value = yaml.safe_load(text)
    except yaml.YAMLError:
        return []
    return value if isinstance(value, list) else []


def mcap_file_metadata(path: str | os.PathLike[str]) -> dict[str, Any]:
    """Build v9 metadata for one MCAP file from its summary section.

    Args:
        path: An ``.mcap`` (or ``.mcap.zstd``) file with a summary.

    Returns:
        The ``rosbag2_bagfile_information`` mapping.

    Raises:
        BagError: If the file is unreadable or has no summary (a truncated
            recording: run ``vaa bag repair`` on its directory).
    """
    path = Path(path)
    with open_mcap(path) as stream:
        try:
            summary = make_reader(stream).get_summary()
        except Exception as exc:  # mcap raises many types for damaged data
            raise BagError(f'{path} is not a readable MCAP file ({exc}); if a recorder was '
                           f'killed, run `vaa bag repair {path.parent}`') from None
    if summary is None or summary.statistics is None:
        raise BagError(f'{path} has no MCAP summary (truncated?): run `vaa bag repair '
                       f'{path.parent}`')
    stats = summary.statistics
    counts = stats.channel_message_counts
    topics = []
    for channel_id, channel in sorted(summary.channels.items()):
        schema = summary.schemas.get(channel.schema_id)
        topics.append(TopicStats(
            channel.topic, schema.name if schema is not None else '',
            _qos_list(channel.metadata.get('offered_qos_profiles')),
            channel.metadata.get('topic_type_hash', ''), counts.get(channel_id, 0)))
    files = [FileStats(path.name, stats.message_start_time, stats.message_end_time,
                       stats.message_count)]
    return build_metadata(topics, files)['rosbag2_bagfile_information']


def summarize(bag: str | os.PathLike[str]) -> BagSummary:
    """Describe a bag directory or a single MCAP file.

    Args:
        bag: The bag directory, or one ``.mcap`` / ``.mcap.zstd`` file.

    Returns:
        Its :class:`BagSummary`.

    Raises:
        BagError: With a one-line reason if it is missing or unreadable.
    """
    path = Path(bag)
    if path.is_file():
        info = mcap_file_metadata(path)
    else:
        info = read_metadata(path)
    files = bag_files(path)
    return BagSummary(path, files, info, sum(f.stat().st_size for f in files))


def topic_sizes(bag: str | os.PathLike[str]) -> dict[str, int]:
    """Sum the serialized sizes of the messages of each topic (reads the whole bag).

    Args:
        bag: The bag directory, or one MCAP file.

    Returns:
        Topic name -> bytes of CDR data.
    """
    sizes: dict[str, int] = {}
    for message in iter_messages(bag):
        sizes[message.topic] = sizes.get(message.topic, 0) + len(message.data)
    return sizes
