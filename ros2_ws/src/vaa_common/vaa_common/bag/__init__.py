"""rosbag2 bags (MCAP storage, metadata version 9, ROS 2 Jazzy) in pure Python.

:class:`BagWriter` writes a bag directory from raw CDR bytes, so recorders
and offline tools need no rosbag2 C++ libraries; :func:`iter_messages` reads
one back. :func:`message_definition` and :func:`type_hash` give the schema
text and RIHS01 hash rosbag2 stores per type, from the ament index. No
module here imports rclpy or message packages; times are integer ns.
"""

from __future__ import annotations

from vaa_common.bag.definitions import message_definition, type_hash
from vaa_common.bag.errors import BagError
from vaa_common.bag.profiles import INFINITE_NS, QosProfile
from vaa_common.bag.reader import BagMessage, iter_messages
from vaa_common.bag.writer import BagWriter

__all__ = [
    'INFINITE_NS', 'BagError', 'BagMessage', 'BagWriter', 'QosProfile', 'iter_messages',
    'message_definition', 'type_hash',
]
