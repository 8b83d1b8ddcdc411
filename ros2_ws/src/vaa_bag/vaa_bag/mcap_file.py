"""A lean MCAP file writer (chunked, optional zstd, with summary and Statistics).

Why not ``mcap.writer.Writer``: it builds a record object and writes its
fields one by one for every message, about 4 us per message in Python; a
batch simulation writes about 1200 messages per simulated second. Here a
message is one ``struct.pack`` appended to the open chunk (about 1 us).
Reading stays with the ``mcap`` package, which the tests use to check every
file this writes.

Layout written (MCAP specification, version 0): magic, Header, then Schema
and Channel records as they are registered, Chunks each followed by their
MessageIndex records, DataEnd (with the data-section CRC), the summary
(Schemas, Channels, Statistics, ChunkIndexes), one SummaryOffset per group,
Footer (with the summary CRC), magic. Integers are little endian.

Flush policy: the stream is flushed to the operating system after every
chunk (and its MessageIndex records), so when the writing process is killed
(SIGKILL, a crash) every complete chunk is already in the file; only the
open chunk is lost. :meth:`McapFileWriter.close_chunk` closes the open chunk
early, which lets a recorder bound that loss in time.
"""

from __future__ import annotations

import struct
import zlib
from typing import IO

MAGIC = b'\x89MCAP0\r\n'
_HEADER, _FOOTER, _SCHEMA, _CHANNEL, _MESSAGE, _CHUNK = 0x01, 0x02, 0x03, 0x04, 0x05, 0x06
_MESSAGE_INDEX, _CHUNK_INDEX, _STATISTICS = 0x07, 0x08, 0x0B
_SUMMARY_OFFSET, _DATA_END = 0x0E, 0x0F

_MESSAGE_HEAD = struct.Struct('<BQHIQQ')   # opcode, length, channel, sequence, log, publish
_MESSAGE_FIXED = 2 + 4 + 8 + 8


def _string(text: str) -> bytes:
    data = text.encode('utf-8')
    return struct.pack('<I', len(data)) + data


def _record(opcode: int, content: bytes) -> bytes:
    return struct.pack('<BQ', opcode, len(content)) + content


def _map(entries: bytes) -> bytes:
    return struct.pack('<I', len(entries)) + entries


class McapFileWriter:
    """Writes one MCAP file to a binary stream.

    Args:
        stream: A writable binary file object (not closed by this class).
        chunk_size: Flush a chunk once its uncompressed records reach this size [bytes].
        compression: ``None`` or ``'zstd'`` (chunk compression).
    """

    def __init__(self, stream: IO[bytes], chunk_size: int, compression: str | None) -> None:
        """Prepare; nothing is written before :meth:`start`."""
        if compression not in (None, 'zstd'):
            raise ValueError(f'unsupported compression {compression!r}')
        self._out = stream
        self._chunk_size = chunk_size
        self._compression = compression or ''
        self._compressor = None
        if compression == 'zstd':
            import zstandard

            self._compressor = zstandard.ZstdCompressor()
        self._pos = 0
        self._crc = 0
        self._schemas: list[bytes] = []
        self._channels: list[bytes] = []
        self._chunk_indexes: list[bytes] = []
        self._chunk = bytearray()
        self._index: dict[int, list[int]] = {}      # channel -> flat [log, offset, ...]
        self._chunk_start = 0
        self._chunk_end = 0
        self._count = 0
        self._start = 0
        self._end = 0
        self._channel_counts: dict[int, int] = {}

    @property
    def size(self) -> int:
        """Bytes the file would have if the open chunk were closed now (summary excluded)."""
        return self._pos + len(self._chunk)

    @property
    def message_count(self) -> int:
        """Messages added so far."""
        return self._count

    @property
    def open_chunk_bytes(self) -> int:
        """Uncompressed bytes of the open chunk (0 when none is open)."""
        return len(self._chunk)

    def close_chunk(self) -> None:
        """Write the open chunk now (if any) and flush the stream to the operating system."""
        self._flush_chunk()
        self._out.flush()

    def _write(self, data: bytes) -> None:
        self._out.write(data)
        self._pos += len(data)
        self._crc = zlib.crc32(data, self._crc)

    def start(self, profile: str, library: str) -> None:
        """Write the magic and the Header record."""
        self._write(MAGIC + _record(_HEADER, _string(profile) + _string(library)))

    def register_schema(self, name: str, encoding: str, data: bytes) -> int:
        """Write a Schema record; return its id (1, 2, ...)."""
        schema_id = len(self._schemas) + 1
        record = _record(_SCHEMA, struct.pack('<H', schema_id) + _string(name) + _string(encoding)
                         + struct.pack('<I', len(data)) + data)
        self._schemas.append(record)
        self._write(record)
        return schema_id

    def register_channel(self, topic: str, message_encoding: str, schema_id: int,
                         metadata: dict[str, str]) -> int:
        """Write a Channel record; return its id (1, 2, ...)."""
        channel_id = len(self._channels) + 1
        entries = b''.join(_string(k) + _string(v) for k, v in metadata.items())
        record = _record(_CHANNEL, struct.pack('<HH', channel_id, schema_id) + _string(topic)
                         + _string(message_encoding) + _map(entries))
        self._channels.append(record)
        self._channel_counts[channel_id] = 0
        self._write(record)
        return channel_id

    def add_message(self, channel_id: int, log_time: int, data: bytes, publish_time: int,
                    sequence: int) -> None:
        """Append a Message record to the open chunk (times in ns)."""
        chunk = self._chunk
        if not chunk:
            self._chunk_start = self._chunk_end = log_time
        elif log_time < self._chunk_start:
            self._chunk_start = log_time
        elif log_time > self._chunk_end:
            self._chunk_end = log_time
        index = self._index.get(channel_id)
        if index is None:
            index = self._index[channel_id] = []
        index.append(log_time)
        index.append(len(chunk))
        chunk += _MESSAGE_HEAD.pack(_MESSAGE, _MESSAGE_FIXED + len(data), channel_id, sequence,
                                    log_time, publish_time)
        chunk += data
        if self._count == 0:
            self._start = self._end = log_time
        else:
            self._start = min(self._start, log_time)
            self._end = max(self._end, log_time)
        self._count += 1
        self._channel_counts[channel_id] += 1
        if len(chunk) >= self._chunk_size:
            self._flush_chunk()

    def _flush_chunk(self) -> None:
        if not self._chunk:
            return
        records = bytes(self._chunk)
        payload = records if self._compressor is None else self._compressor.compress(records)
        content = (struct.pack('<QQQI', self._chunk_start, self._chunk_end, len(records),
                               zlib.crc32(records))
                   + _string(self._compression) + struct.pack('<Q', len(payload)) + payload)
        chunk_offset = self._pos
        self._write(_record(_CHUNK, content))
        chunk_length = self._pos - chunk_offset
        index_start = self._pos
        offsets = bytearray()
        for channel_id in sorted(self._index):
            pairs = self._index[channel_id]
            offsets += struct.pack('<HQ', channel_id, self._pos)
            entries = struct.pack(f'<{len(pairs)}Q', *pairs)
            self._write(_record(_MESSAGE_INDEX, struct.pack('<H', channel_id) + _map(entries)))
        self._chunk_indexes.append(_record(_CHUNK_INDEX, (
            struct.pack('<QQQQ', self._chunk_start, self._chunk_end, chunk_offset, chunk_length)
            + _map(bytes(offsets)) + struct.pack('<Q', self._pos - index_start)
            + _string(self._compression) + struct.pack('<QQ', len(payload), len(records)))))
        self._chunk = bytearray()
        self._index = {}
        self._out.flush()

    def finish(self) -> None:
        """Flush the last chunk and write DataEnd, the summary and the Footer."""
        self._flush_chunk()
        self._write(_record(_DATA_END, struct.pack('<I', self._crc)))
        counts = b''.join(struct.pack('<HQ', channel, n)
                          for channel, n in sorted(self._channel_counts.items()))
        statistics = _record(_STATISTICS, struct.pack(
            '<QHIIIIQQ', self._count, len(self._schemas), len(self._channels), 0, 0,
            len(self._chunk_indexes), self._start, self._end) + _map(counts))
        summary = bytearray()
        summary_start = self._pos
        groups = []
        for opcode, records in ((_SCHEMA, self._schemas), (_CHANNEL, self._channels),
                                (_STATISTICS, [statistics]), (_CHUNK_INDEX, self._chunk_indexes)):
            if records:
                group = b''.join(records)
                groups.append((opcode, summary_start + len(summary), len(group)))
                summary += group
        offset_start = summary_start + len(summary)
        for opcode, start, length in groups:
            summary += _record(_SUMMARY_OFFSET, struct.pack('<BQQ', opcode, start, length))
        footer_head = struct.pack('<BQQQ', _FOOTER, 8 + 8 + 4, summary_start, offset_start)
        crc = zlib.crc32(footer_head, zlib.crc32(bytes(summary)))
        self._write(bytes(summary) + footer_head + struct.pack('<I', crc) + MAGIC)
        self._out.flush()
