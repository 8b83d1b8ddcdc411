"""rosbag2 bags (MCAP storage, metadata version 9, ROS 2 Jazzy) in pure Python.

:class:`BagWriter` writes a bag directory from raw CDR bytes (chunked,
optional zstd, split by size or duration, crash-safe chunk flushing), so
recorders and offline tools need no rosbag2 C++ libraries;
:func:`iter_messages` reads one back and :func:`summarize` describes it.
:class:`McapWalker` reads what a killed recorder left.
:func:`message_definition` and :func:`type_hash` give the schema text and
RIHS01 hash rosbag2 stores per type, from the ament index. No module here
imports rclpy or message packages; times are integer ns.
"""

from __future__ import annotations

from vaa_bag.definitions import message_definition, type_hash
from vaa_bag.errors import BagError
from vaa_bag.metadata import (
    FileStats,
    TopicStats,
    build_metadata,
    read_metadata,
    write_metadata,
)
from vaa_bag.profiles import INFINITE_NS, QosProfile
from vaa_bag.reader import BagMessage, bag_files, iter_messages
from vaa_bag.recover import McapWalker
from vaa_bag.summary import BagSummary, summarize, topic_sizes
from vaa_bag.writer import BagWriter

__all__ = [
    'INFINITE_NS', 'BagError', 'BagMessage', 'BagSummary', 'BagWriter', 'FileStats',
    'McapWalker', 'QosProfile', 'TopicStats', 'bag_files', 'build_metadata', 'iter_messages',
    'message_definition', 'read_metadata', 'summarize', 'topic_sizes', 'type_hash',
    'write_metadata',
]
