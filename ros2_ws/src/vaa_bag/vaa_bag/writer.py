"""Write rosbag2 bags (MCAP storage, metadata version 9) from raw CDR bytes.

A bag is a directory ``<dir>/`` holding ``<dir>_0.mcap`` (then ``_1``,
``_2``... when split by size or duration) and ``metadata.yaml``, the layout
``ros2 bag record -s mcap`` produces on Jazzy, so ``ros2 bag info/play``,
``rosbags`` and Foxglove read it. Messages are the serialized CDR bytes
(4-byte encapsulation header included) exactly as a raw subscription
delivers them; this module never imports rclpy or message packages. All
times are integer nanoseconds since the Unix epoch.

Compression, two kinds, as in rosbag2:

* chunk compression (``compression='zstd'``): the MCAP chunks are zstd
  compressed (rosbag2's ``zstd_fast`` / ``zstd_small`` storage presets).
  rosbag2 then leaves ``compression_format`` and ``compression_mode`` of
  metadata.yaml empty: they describe rosbag2's own compression, not MCAP's.
* file compression (``file_compression='zstd'``, ``ros2 bag record
  --compression-mode file --compression-format zstd``): each finished file
  is compressed whole into ``<name>_N.mcap.zstd``; metadata.yaml then says
  ``compression_format: zstd``, ``compression_mode: FILE``.

Splitting: with ``max_bag_size`` [bytes] or ``max_bag_duration_ns``, a new
file is started before the message that would exceed the limit; each file is
a complete MCAP file with every schema and channel, and metadata.yaml (also
rewritten at every split) lists all of them.

Crash safety: every complete chunk is flushed to the operating system (see
:mod:`vaa_bag.mcap_file`); :meth:`BagWriter.flush` closes the open
chunk early. After a SIGKILL, ``vaa bag repair`` recovers the complete chunks.
"""

from __future__ import annotations

import operator
import os
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path
from types import TracebackType
from typing import IO, Any

import yaml

from vaa_bag.definitions import canonical_type_name, message_definition
from vaa_bag.definitions import type_hash as installed_type_hash
from vaa_bag.errors import BagError
from vaa_bag.mcap_file import McapFileWriter
from vaa_bag.metadata import (
    METADATA_VERSION,
    FileStats,
    TopicStats,
    build_metadata,
    write_metadata,
)
from vaa_bag.profiles import QosProfile

__all__ = ['DEFAULT_CHUNK_SIZE', 'LIBRARY', 'METADATA_VERSION', 'BagWriter', 'compress_file',
           'qos_yaml']

#: ``library`` string of the MCAP header.
LIBRARY = 'vaa_bag'
#: Default MCAP chunk size [bytes], rosbag2's default.
DEFAULT_CHUNK_SIZE = 768 * 1024

_COMPRESSION = (None, 'zstd')
_MAX_TIME_NS = 2**64 - 1


@dataclass
class _Topic:
    """Book-keeping of one registered topic."""

    type_name: str
    qos: tuple[QosProfile, ...]
    type_hash: str
    message_count: int = 0
    last_sequence: int = 0


def _time_ns(value: Any, what: str) -> int:
    """Return ``value`` as an MCAP timestamp [ns] (unsigned 64-bit), or raise BagError."""
    if type(value) is int and 0 <= value <= _MAX_TIME_NS:   # the common case, quickly
        return value
    if isinstance(value, bool):
        raise BagError(f'{what} must be an integer [ns], got {value!r}')
    try:
        ns = operator.index(value)
    except TypeError:
        raise BagError(f'{what} must be an integer [ns], got {value!r}') from None
    if not 0 <= ns <= _MAX_TIME_NS:
        raise BagError(f'{what} {ns} ns is outside [0, 2**64 - 1]')
    return ns


def _non_negative(value: Any, what: str) -> int:
    if isinstance(value, bool) or not isinstance(value, int) or value < 0:
        raise BagError(f'{what} must be a non-negative integer, got {value!r}')
    return value


def qos_yaml(profiles: Sequence[QosProfile]) -> str:
    r"""Serialize offered QoS profiles as the YAML list rosbag2 puts in MCAP channel metadata.

    Args:
        profiles: The offered profiles (may be empty).

    Returns:
        A YAML document of a list of mappings (``'[]\n'`` when empty).
    """
    return yaml.safe_dump([p.to_dict() for p in profiles], sort_keys=False)


def compress_file(path: Path) -> Path:
    """Compress one finished file whole with zstd into ``<path>.zstd`` and delete ``path``.

    The compressed file appears under its final name only once complete
    (written as ``.zstd.partial``, then renamed).

    Args:
        path: The file to compress.

    Returns:
        The path of the compressed file.
    """
    import zstandard

    target = path.with_name(path.name + '.zstd')
    partial = path.with_name(path.name + '.zstd.partial')
    with open(path, 'rb') as source, open(partial, 'wb') as sink:
        zstandard.ZstdCompressor().copy_stream(source, sink)
    partial.replace(target)
    path.unlink()
    return target


class BagWriter:
    """Writer of one rosbag2 bag directory (MCAP files, metadata version 9).

    Use as a context manager; the bag is complete once :meth:`close` has run
    (the MCAP summary and Statistics of the last file, then ``metadata.yaml``).

    Example::

        with BagWriter('/tmp/flight', compression='zstd') as bag:
            bag.add_topic('/uav/imu', 'sensor_msgs/msg/Imu', QosProfile(depth=5))
            bag.write('/uav/imu', cdr_bytes, log_time_ns)
    """

    def __init__(self, path: str | os.PathLike[str], compression: str | None = None,
                 chunk_size: int = DEFAULT_CHUNK_SIZE, *, max_bag_size: int = 0,
                 max_bag_duration_ns: int = 0, file_compression: str | None = None,
                 custom_data: dict[str, str] | None = None) -> None:
        """Create the bag directory and open its first MCAP file.

        Args:
            path: The bag directory to create (parents are created too). The
                MCAP files are ``<path>/<basename>_0.mcap``, ``_1``...
            compression: ``None`` (uncompressed chunks) or ``'zstd'`` (zstd chunks).
            chunk_size: Target MCAP chunk size [bytes].
            max_bag_size: Split when a file reaches this size [bytes]; 0 = never.
            max_bag_duration_ns: Split when a file spans this much log time [ns]; 0 = never.
            file_compression: ``None`` or ``'zstd'``: compress each finished file whole.
            custom_data: ``custom_data`` of metadata.yaml (string keys and values).

        Raises:
            BagError: If ``path`` already exists, cannot be created, or an
                argument is invalid.
        """
        if compression not in _COMPRESSION:
            raise BagError(f'compression must be None or \'zstd\', got {compression!r}')
        if file_compression not in _COMPRESSION:
            raise BagError(
                f'file_compression must be None or \'zstd\', got {file_compression!r}')
        if isinstance(chunk_size, bool) or not isinstance(chunk_size, int) or chunk_size <= 0:
            raise BagError(f'chunk_size must be a positive integer [bytes], got {chunk_size!r}')
        self._max_size = _non_negative(max_bag_size, 'max_bag_size')
        self._max_duration = _non_negative(max_bag_duration_ns, 'max_bag_duration_ns')
        if custom_data is not None and not all(
                isinstance(k, str) and isinstance(v, str) for k, v in custom_data.items()):
            raise BagError('custom_data must map strings to strings')
        self._dir = Path(path)
        if not self._dir.name:
            raise BagError(f'{str(path)!r} does not name a bag directory')
        try:
            self._dir.mkdir(parents=True, exist_ok=False)
        except FileExistsError:
            raise BagError(f'{self._dir} already exists; refusing to write into it') from None
        except OSError as exc:
            raise BagError(f'cannot create {self._dir}: {exc.strerror}') from None
        self._compression = compression
        self._file_compression = file_compression
        self._chunk_size = chunk_size
        self._custom_data = dict(custom_data) if custom_data else None
        self._topics: dict[str, _Topic] = {}
        self._files: list[FileStats] = []
        self._stream: IO[bytes] | None = None
        self._mcap: McapFileWriter
        self._schemas: dict[str, int] = {}      # type -> schema id in the open file
        self._channels: dict[str, int] = {}     # topic -> channel id in the open file
        self._closed = False
        self._open_file()

    # --- properties -------------------------------------------------------------------------

    @property
    def path(self) -> Path:
        """The bag directory."""
        return self._dir

    @property
    def closed(self) -> bool:
        """Whether :meth:`close` has run."""
        return self._closed

    @property
    def files(self) -> list[str]:
        """File names (relative to :attr:`path`) written so far, the open one last."""
        return [f.path for f in self._files]

    @property
    def message_count(self) -> int:
        """Messages written so far, over all files."""
        return sum(f.message_count for f in self._files)

    @property
    def size(self) -> int:
        """Bytes of the finished files plus the open file (its open chunk included)."""
        total = 0
        for entry in self._files[:-1]:
            try:
                total += (self._dir / entry.path).stat().st_size
            except OSError:
                pass
        return total + (self._mcap.size if self._stream is not None else 0)

    @property
    def open_chunk_bytes(self) -> int:
        """Uncompressed bytes buffered in the open chunk (lost if the process is killed)."""
        return self._mcap.open_chunk_bytes if self._stream is not None else 0

    # --- context manager --------------------------------------------------------------------

    def __enter__(self) -> BagWriter:
        """Return the writer itself."""
        return self

    def __exit__(self, exc_type: type[BaseException] | None, exc: BaseException | None,
                 tb: TracebackType | None) -> None:
        """Close the bag, also when the block raised (what was written is kept)."""
        self.close()

    # --- files ------------------------------------------------------------------------------

    def _open_file(self) -> None:
        """Open ``<name>_<N>.mcap`` and register every known topic in it."""
        name = f'{self._dir.name}_{len(self._files)}.mcap'
        try:
            self._stream = open(self._dir / name, 'wb')
        except OSError as exc:
            raise BagError(f'cannot create {self._dir / name}: {exc.strerror}') from None
        self._mcap = McapFileWriter(self._stream, chunk_size=self._chunk_size,
                                    compression=self._compression)
        self._mcap.start(profile='ros2', library=LIBRARY)
        self._files.append(FileStats(name))
        self._schemas = {}
        self._channels = {}
        for topic, entry in self._topics.items():
            self._register(topic, entry)
        self._stream.flush()

    def _finish_file(self) -> None:
        """Finish the open MCAP file (summary, footer) and compress it if asked."""
        stream, self._stream = self._stream, None
        if stream is None:
            return
        try:
            self._mcap.finish()
        finally:
            stream.close()
        if self._file_compression == 'zstd':
            entry = self._files[-1]
            try:
                entry.path = compress_file(self._dir / entry.path).name
            except OSError as exc:
                raise BagError(f'cannot compress {self._dir / entry.path}: {exc}') from None

    def _register(self, topic: str, entry: _Topic) -> None:
        """Write the schema (once per type and file) and the channel of a topic."""
        schema_id = self._schemas.get(entry.type_name)
        if schema_id is None:
            definition = message_definition(entry.type_name)
            schema_id = self._mcap.register_schema(
                name=entry.type_name, encoding='ros2msg', data=definition.encode('utf-8'))
            self._schemas[entry.type_name] = schema_id
        self._channels[topic] = self._mcap.register_channel(
            topic=topic, message_encoding='cdr', schema_id=schema_id,
            metadata={'offered_qos_profiles': qos_yaml(entry.qos),
                      'topic_type_hash': entry.type_hash})

    def _check_open(self) -> None:
        if self._closed:
            raise BagError(f'bag {self._dir} is already closed')

    def split(self) -> None:
        """Finish the open file and continue in the next one (``_N+1``); rewrite metadata.yaml.

        Does nothing when the open file has no message yet.

        Raises:
            BagError: If the bag is closed or a file cannot be written.
        """
        self._check_open()
        if self._files[-1].message_count == 0:
            return
        self._finish_file()
        self._open_file()
        # Lists the finished files only: valid for readers even if the process dies now.
        write_metadata(self._dir, self._metadata(self._files[:-1]))

    def flush(self) -> None:
        """Write the open chunk now and flush it to the operating system.

        After this, killing the process loses nothing written so far
        (``vaa bag repair`` recovers it). Small chunks cost a little space and
        read speed, so call it periodically (e.g. every second), not per message.
        """
        if self._stream is not None:
            self._mcap.close_chunk()

    # --- topics and messages ----------------------------------------------------------------

    def add_topic(self, topic: str, type_name: str,
                  qos: QosProfile | Sequence[QosProfile] | None = None,
                  type_hash: str | None = None) -> None:
        """Register a topic: its schema (once per type) and its MCAP channel.

        Registering the same topic again with the same type and QoS does nothing.

        Args:
            topic: Fully qualified topic name, e.g. ``/uav/imu``.
            type_name: ``pkg/msg/Type`` of its messages; must be installed
                (found through the ament index).
            qos: The publisher's offered QoS, or a sequence with one profile per
                publisher (rosbag2 v9 records a list); default ``[QosProfile()]``.
            type_hash: The RIHS01 hash the publishers announced; default the
                installed type's hash.

        Raises:
            BagError: If the bag is closed, the name or type is invalid or unknown,
                or the topic is already registered differently.
        """
        self._check_open()
        if qos is None:
            profiles: tuple[QosProfile, ...] = (QosProfile(),)
        elif isinstance(qos, QosProfile):
            profiles = (qos,)
        elif isinstance(qos, Sequence) and not isinstance(qos, str | bytes):
            profiles = tuple(qos)
        else:
            raise BagError(f'qos must be a vaa_bag.QosProfile, got {type(qos).__name__}')
        if not all(isinstance(p, QosProfile) for p in profiles):
            raise BagError('qos must hold vaa_bag.QosProfile values')
        if not isinstance(topic, str) or not topic.startswith('/') or len(topic) < 2:
            raise BagError(f'topic {topic!r} is not a fully qualified name like /uav/imu')
        canonical = canonical_type_name(type_name)
        known = self._topics.get(topic)
        if known is not None:
            if (known.type_name, known.qos) != (canonical, profiles):
                raise BagError(f'topic {topic} is already registered as {known.type_name} '
                               'with another type or QoS')
            return
        installed = installed_type_hash(canonical)
        if type_hash is not None and not (isinstance(type_hash, str)
                                          and type_hash.startswith('RIHS01_')):
            raise BagError(f'type_hash {type_hash!r} is not a RIHS01 hash')
        entry = _Topic(canonical, profiles, type_hash or installed)
        self._register(topic, entry)
        self._stream.flush()   # a killed recorder still leaves the channel on disk
        self._topics[topic] = entry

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
            BagError: If the bag is closed, the topic is not registered, an
                argument has the wrong type or range, or a file cannot be written.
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
        current = self._files[-1]
        if current.message_count and (
                (self._max_duration and log_ns - current.start_ns >= self._max_duration)
                or (self._max_size and self._mcap.size >= self._max_size)):
            self.split()
            current = self._files[-1]
        entry.last_sequence += 1
        try:
            self._mcap.add_message(channel_id=self._channels[topic], log_time=log_ns,
                                   data=bytes(data), publish_time=publish_ns,
                                   sequence=entry.last_sequence)
        except OSError as exc:
            raise BagError(f'cannot write {self._dir / current.path}: {exc}') from None
        entry.message_count += 1
        current.add(log_ns)

    def close(self) -> None:
        """Finish the last MCAP file (summary, Statistics) and write ``metadata.yaml``.

        Calling it again does nothing.
        """
        if self._closed:
            return
        self._closed = True
        try:
            self._finish_file()
        finally:
            write_metadata(self._dir, self.metadata())

    def metadata(self) -> dict[str, Any]:
        """Return the ``metadata.yaml`` content for what has been written so far.

        Returns:
            ``{'rosbag2_bagfile_information': {...}}`` in version 9 layout;
            times in ns, 0 when no message was written.
        """
        return self._metadata(self._files)

    def _metadata(self, files: list[FileStats]) -> dict[str, Any]:
        topics = [TopicStats(name, t.type_name, [q.to_dict() for q in t.qos], t.type_hash,
                             t.message_count) for name, t in self._topics.items()]
        zstd_files = self._file_compression == 'zstd'
        return build_metadata(topics, files,
                              compression_format='zstd' if zstd_files else '',
                              compression_mode='FILE' if zstd_files else '',
                              custom_data=self._custom_data)

