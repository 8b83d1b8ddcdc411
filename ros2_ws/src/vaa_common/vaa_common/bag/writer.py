"""Write rosbag2 bags (MCAP storage, metadata version 9) from raw CDR bytes.

A bag is a directory ``<dir>/`` holding ``<dir>_0.mcap`` and
``metadata.yaml``, the layout ``ros2 bag record -s mcap`` produces on Jazzy,
so ``ros2 bag info/play``, ``rosbags`` and Foxglove read it. Messages are the
serialized CDR bytes (4-byte encapsulation header included) exactly as a raw
subscription delivers them; this module never imports rclpy or message
packages. All times are integer nanoseconds since the Unix epoch.

Compression: ``'zstd'`` compresses the MCAP chunks (rosbag2's ``zstd_fast`` /
``zstd_small`` storage presets). rosbag2 then leaves ``compression_format``
and ``compression_mode`` of metadata.yaml empty, because those describe
rosbag2's own file/message compression, not MCAP chunk compression.
"""

from __future__ import annotations

import operator
import os
from dataclasses import dataclass
from pathlib import Path
from types import TracebackType
from typing import IO, Any

import yaml

from vaa_common.bag.definitions import canonical_type_name, message_definition, type_hash
from vaa_common.bag.errors import BagError
from vaa_common.bag.mcap_file import McapFileWriter
from vaa_common.bag.profiles import QosProfile

#: ``library`` string of the MCAP header.
LIBRARY = 'vaa_common.bag'
#: metadata.yaml version written (Jazzy).
METADATA_VERSION = 9
#: Default MCAP chunk size [bytes], rosbag2's default.
DEFAULT_CHUNK_SIZE = 768 * 1024

_COMPRESSION = (None, 'zstd')
_MAX_TIME_NS = 2**64 - 1


@dataclass
class _Topic:
    """Book-keeping of one registered topic."""

    type_name: str
    qos: QosProfile
    type_hash: str
    channel_id: int
    message_count: int = 0
    last_sequence: int = 0


def _time_ns(value: Any, what: str) -> int:
    """Return ``value`` as an MCAP timestamp [ns] (unsigned 64-bit), or raise BagError."""
    if isinstance(value, bool):
        raise BagError(f'{what} must be an integer [ns], got {value!r}')
    try:
        ns = operator.index(value)
    except TypeError:
        raise BagError(f'{what} must be an integer [ns], got {value!r}') from None
    if not 0 <= ns <= _MAX_TIME_NS:
        raise BagError(f'{what} {ns} ns is outside [0, 2**64 - 1]')
    return ns


def qos_yaml(profiles: list[QosProfile]) -> str:
    r"""Serialize offered QoS profiles as the YAML list rosbag2 puts in MCAP channel metadata.

    Args:
        profiles: The offered profiles (may be empty).

    Returns:
        A YAML document of a list of mappings (``'[]\n'`` when empty).
    """
    return yaml.safe_dump([p.to_dict() for p in profiles], sort_keys=False)


class BagWriter:
    """Writer of one rosbag2 bag directory (one MCAP file, metadata version 9).

    Use as a context manager; the bag is complete once :meth:`close` has run
    (the MCAP summary and Statistics, then ``metadata.yaml``).

    Example::

        with BagWriter('/tmp/flight', compression='zstd') as bag:
            bag.add_topic('/uav/imu', 'sensor_msgs/msg/Imu', QosProfile(depth=5))
            bag.write('/uav/imu', cdr_bytes, log_time_ns)
    """

    def __init__(self, path: str | os.PathLike[str], compression: str | None = None,
                 chunk_size: int = DEFAULT_CHUNK_SIZE) -> None:
        """Create the bag directory and open its MCAP file.

        Args:
            path: The bag directory to create (parents are created too). The
                MCAP file is ``<path>/<basename>_0.mcap``.
            compression: ``None`` (uncompressed chunks) or ``'zstd'`` (zstd chunks).
            chunk_size: Target MCAP chunk size [bytes].

        Raises:
            BagError: If ``path`` already exists, cannot be created, or an
                argument is invalid.
        """
        if compression not in _COMPRESSION:
            raise BagError(f'compression must be None or \'zstd\', got {compression!r}')
        if isinstance(chunk_size, bool) or not isinstance(chunk_size, int) or chunk_size <= 0:
            raise BagError(f'chunk_size must be a positive integer [bytes], got {chunk_size!r}')
        self._dir = Path(path)
        if not self._dir.name:
            raise BagError(f'{str(path)!r} does not name a bag directory')
        try:
            self._dir.mkdir(parents=True, exist_ok=False)
        except FileExistsError:
            raise BagError(f'{self._dir} already exists; refusing to write into it') from None
        except OSError as exc:
            raise BagError(f'cannot create {self._dir}: {exc.strerror}') from None
        self._file_name = f'{self._dir.name}_0.mcap'
        self._compression = compression
        self._stream: IO[bytes] | None = open(self._dir / self._file_name, 'wb')
        self._mcap = McapFileWriter(self._stream, chunk_size=chunk_size,
                                    compression=compression)
        self._mcap.start(profile='ros2', library=LIBRARY)
        self._schemas: dict[str, int] = {}
        self._topics: dict[str, _Topic] = {}
        self._start_ns: int | None = None
        self._end_ns: int | None = None
        self._message_count = 0

    @property
    def path(self) -> Path:
        """The bag directory."""
        return self._dir

    @property
    def closed(self) -> bool:
        """Whether :meth:`close` has run."""
        return self._stream is None

    def __enter__(self) -> BagWriter:
        """Return the writer itself."""
        return self

    def __exit__(self, exc_type: type[BaseException] | None, exc: BaseException | None,
                 tb: TracebackType | None) -> None:
        """Close the bag, also when the block raised (what was written is kept)."""
        self.close()

    def _check_open(self) -> None:
        if self._stream is None:
            raise BagError(f'bag {self._dir} is already closed')

    def add_topic(self, topic: str, type_name: str, qos: QosProfile | None = None) -> None:
        """Register a topic: its schema (once per type) and its MCAP channel.

        Registering the same topic again with the same type and QoS does nothing.

        Args:
            topic: Fully qualified topic name, e.g. ``/uav/imu``.
            type_name: ``pkg/msg/Type`` of its messages; must be installed
                (found through the ament index).
            qos: The publisher's offered QoS; default :class:`QosProfile()`.

        Raises:
            BagError: If the bag is closed, the name or type is invalid or unknown,
                or the topic is already registered differently.
        """
        self._check_open()
        qos = QosProfile() if qos is None else qos
        if not isinstance(topic, str) or not topic.startswith('/') or len(topic) < 2:
            raise BagError(f'topic {topic!r} is not a fully qualified name like /uav/imu')
        if not isinstance(qos, QosProfile):
            raise BagError(f'qos must be a vaa_common.bag.QosProfile, got {type(qos).__name__}')
        canonical = canonical_type_name(type_name)
        known = self._topics.get(topic)
        if known is not None:
            if (known.type_name, known.qos) != (canonical, qos):
                raise BagError(f'topic {topic} is already registered as {known.type_name} '
                               'with another type or QoS')
            return
        digest = type_hash(canonical)
        schema_id = self._schemas.get(canonical)
        if schema_id is None:
            definition = message_definition(canonical)
            schema_id = self._mcap.register_schema(
                name=canonical, encoding='ros2msg', data=definition.encode('utf-8'))
            self._schemas[canonical] = schema_id
        channel_id = self._mcap.register_channel(
            topic=topic, message_encoding='cdr', schema_id=schema_id,
            metadata={'offered_qos_profiles': qos_yaml([qos]), 'topic_type_hash': digest})
        self._topics[topic] = _Topic(canonical, qos, digest, channel_id)

    def write(self, topic: str, data: bytes | bytearray | memoryview, log_time_ns: int,
              publish_time_ns: int | None = None) -> None:
        """Append one serialized message.

        Messages may come in any time order; readers sort by log time.

        Args:
            topic: A topic registered with :meth:`add_topic`.
            data: The CDR bytes, including the 4-byte encapsulation header.
            log_time_ns: Receive time [ns since the Unix epoch]; playback schedules by it.
            publish_time_ns: Send time [ns since the Unix epoch]; default ``log_time_ns``.

        Raises:
            BagError: If the bag is closed, the topic is not registered, or an
                argument has the wrong type or range.
        """
        self._check_open()
        entry = self._topics.get(topic)
        if entry is None:
            raise BagError(f'topic {topic!r} is not registered; call add_topic first')
        if not isinstance(data, bytes | bytearray | memoryview):
            raise BagError(f'data for {topic} must be CDR bytes, got {type(data).__name__}')
        log_ns = _time_ns(log_time_ns, 'log_time_ns')
        publish_ns = log_ns if publish_time_ns is None else _time_ns(
            publish_time_ns, 'publish_time_ns')
        entry.last_sequence += 1
        self._mcap.add_message(channel_id=entry.channel_id, log_time=log_ns, data=bytes(data),
                               publish_time=publish_ns, sequence=entry.last_sequence)
        entry.message_count += 1
        self._message_count += 1
        self._start_ns = log_ns if self._start_ns is None else min(self._start_ns, log_ns)
        self._end_ns = log_ns if self._end_ns is None else max(self._end_ns, log_ns)

    def close(self) -> None:
        """Finish the MCAP file (summary, Statistics) and write ``metadata.yaml``.

        Calling it again does nothing.
        """
        if self._stream is None:
            return
        stream, self._stream = self._stream, None
        try:
            self._mcap.finish()
        finally:
            stream.close()
        metadata = self.metadata()
        target = self._dir / 'metadata.yaml'
        partial = target.with_suffix('.yaml.partial')
        partial.write_text(yaml.safe_dump(metadata, sort_keys=False), encoding='utf-8')
        partial.replace(target)

    def metadata(self) -> dict[str, Any]:
        """Return the ``metadata.yaml`` content for what has been written so far.

        Returns:
            ``{'rosbag2_bagfile_information': {...}}`` in version 9 layout;
            times in ns, 0 when no message was written.
        """
        start = self._start_ns or 0
        duration = 0 if self._start_ns is None else self._end_ns - self._start_ns
        topics = [{
            'topic_metadata': {
                'name': name,
                'type': t.type_name,
                'serialization_format': 'cdr',
                'offered_qos_profiles': [t.qos.to_dict()],
                'type_description_hash': t.type_hash,
            },
            'message_count': t.message_count,
        } for name, t in self._topics.items()]
        return {'rosbag2_bagfile_information': {
            'version': METADATA_VERSION,
            'storage_identifier': 'mcap',
            'duration': {'nanoseconds': duration},
            'starting_time': {'nanoseconds_since_epoch': start},
            'message_count': self._message_count,
            'topics_with_message_count': topics,
            # Empty also with zstd: that compresses MCAP chunks, not rosbag2 files/messages.
            'compression_format': '',
            'compression_mode': '',
            'relative_file_paths': [self._file_name],
            'files': [{
                'path': self._file_name,
                'starting_time': {'nanoseconds_since_epoch': start},
                'duration': {'nanoseconds': duration},
                'message_count': self._message_count,
            }],
            'custom_data': None,
            'ros_distro': 'jazzy',
        }}
