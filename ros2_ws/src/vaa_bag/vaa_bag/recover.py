"""Walk the records of an MCAP file front to back, tolerating a truncated or damaged end.

A recorder killed with SIGKILL leaves an MCAP file without its summary and
footer, and maybe with a half-written last record. Seeking readers (which
start from the footer) refuse such a file; :class:`McapWalker` reads it from
the magic on, record by record, and yields every message of every complete
chunk (CRC-checked) and every unchunked message, then reports where and why
it stopped. Pure: stdlib plus the zstd/lz4 decompressors.

Record layout (MCAP specification, version 0): ``opcode u8``, ``length
u64``, content. A Chunk's content is ``start u64, end u64,
uncompressed_size u64, uncompressed_crc u32, compression str,
records_length u64, records``; inside it are Schema, Channel and Message
records.
"""

from __future__ import annotations

import mmap
import os
import struct
import zlib
from collections.abc import Iterator
from dataclasses import dataclass, field
from pathlib import Path
from typing import NamedTuple

from vaa_bag.errors import BagError
from vaa_bag.mcap_file import MAGIC

_HEADER, _FOOTER, _SCHEMA, _CHANNEL, _MESSAGE, _CHUNK = 0x01, 0x02, 0x03, 0x04, 0x05, 0x06
_DATA_END = 0x0F
_U16, _U32, _U64 = struct.Struct('<H'), struct.Struct('<I'), struct.Struct('<Q')
_RECORD_HEAD = struct.Struct('<BQ')
_MESSAGE_FIXED = struct.Struct('<HIQQ')
_CHUNK_FIXED = struct.Struct('<QQQI')


class SchemaRecord(NamedTuple):
    """A Schema record."""

    id: int
    name: str
    encoding: str
    data: bytes


class ChannelRecord(NamedTuple):
    """A Channel record."""

    id: int
    schema_id: int
    topic: str
    message_encoding: str
    metadata: dict[str, str]


class MessageRecord(NamedTuple):
    """A Message record (times in ns)."""

    channel_id: int
    sequence: int
    log_time: int
    publish_time: int
    data: bytes


@dataclass
class WalkResult:
    """What a walk found.

    Attributes:
        profile: Header profile ('' if no Header was read).
        library: Header library.
        schemas: Schema records by id.
        channels: Channel records by id.
        chunks: Complete, valid chunks read.
        bad_chunks: Chunks skipped because their CRC or decompression failed.
        chunk_compression: Compression of the first valid chunk ('' = none).
        messages: Messages yielded.
        orphans: Messages skipped because their channel was unknown.
        complete: Whether the walk reached the Footer and the closing magic.
        data_end: Whether the DataEnd record was reached (the data section is whole).
        valid_bytes: Offset [bytes] just past the last intact record.
        file_size: Size of the file [bytes].
        problem: Why the walk stopped before the end (None when ``complete``).
    """

    profile: str = ''
    library: str = ''
    schemas: dict[int, SchemaRecord] = field(default_factory=dict)
    channels: dict[int, ChannelRecord] = field(default_factory=dict)
    chunks: int = 0
    bad_chunks: int = 0
    chunk_compression: str = ''
    messages: int = 0
    orphans: int = 0
    complete: bool = False
    data_end: bool = False
    valid_bytes: int = 0
    file_size: int = 0
    problem: str | None = None


class _Cursor:
    """Little-endian reads from a buffer, raising IndexError past the end."""

    def __init__(self, buf: bytes | memoryview, pos: int = 0, end: int | None = None) -> None:
        self.buf = buf
        self.pos = pos
        self.end = len(buf) if end is None else end

    def take(self, n: int) -> bytes:
        if n < 0 or self.pos + n > self.end:
            raise IndexError('record runs past its end')
        data = bytes(self.buf[self.pos:self.pos + n])
        self.pos += n
        return data

    def u16(self) -> int:
        return _U16.unpack(self.take(2))[0]

    def u32(self) -> int:
        return _U32.unpack(self.take(4))[0]

    def u64(self) -> int:
        return _U64.unpack(self.take(8))[0]

    def string(self) -> str:
        return self.take(self.u32()).decode('utf-8')

    def string_map(self) -> dict[str, str]:
        end = self.u32() + self.pos
        out: dict[str, str] = {}
        while self.pos < end:
            key = self.string()
            out[key] = self.string()
        return out


def _decompress(compression: str, payload: bytes, size: int) -> bytes:
    if compression == '':
        return payload
    if compression == 'zstd':
        import zstandard

        return zstandard.ZstdDecompressor().decompress(payload, max_output_size=size)
    if compression == 'lz4':
        import lz4.frame

        return lz4.frame.decompress(payload)
    raise ValueError(f'unknown chunk compression {compression!r}')


class McapWalker:
    """Front-to-back reader of one MCAP file that survives truncation.

    Example::

        walker = McapWalker(path)
        for message in walker.messages():
            ...
        print(walker.result.complete, walker.result.problem)

    Args:
        path: The MCAP file (not ``.zstd``).
    """

    def __init__(self, path: str | os.PathLike[str]) -> None:
        """Remember the file; nothing is read before :meth:`messages`."""
        self.path = Path(path)
        self.result = WalkResult()

    def _inner(self, cur: _Cursor, opcode: int) -> MessageRecord | None:
        """Parse a Schema/Channel (remembered) or Message (returned) record's content."""
        result = self.result
        if opcode == _SCHEMA:
            schema_id = cur.u16()
            name, encoding = cur.string(), cur.string()
            data = cur.take(cur.u32())
            if schema_id:
                result.schemas.setdefault(schema_id, SchemaRecord(schema_id, name, encoding,
                                                                  data))
        elif opcode == _CHANNEL:
            channel_id, schema_id = cur.u16(), cur.u16()
            topic, encoding = cur.string(), cur.string()
            result.channels.setdefault(channel_id, ChannelRecord(
                channel_id, schema_id, topic, encoding, cur.string_map()))
        elif opcode == _MESSAGE:
            channel_id, sequence, log_time, publish_time = _MESSAGE_FIXED.unpack(
                cur.take(_MESSAGE_FIXED.size))
            data = cur.take(cur.end - cur.pos)
            if channel_id not in result.channels:
                result.orphans += 1
                return None
            return MessageRecord(channel_id, sequence, log_time, publish_time, data)
        return None

    def _chunk(self, cur: _Cursor) -> list[MessageRecord] | None:
        """Messages of one Chunk record, or None if the chunk is damaged."""
        _start, _end, size, crc = _CHUNK_FIXED.unpack(cur.take(_CHUNK_FIXED.size))
        compression = cur.string()
        payload = cur.take(cur.u64())
        try:
            records = _decompress(compression, payload, size)
        except Exception:  # zstd/lz4 raise their own error types
            return None
        if len(records) != size or (crc and zlib.crc32(records) != crc):
            return None
        out: list[MessageRecord] = []
        inner = _Cursor(records)
        while inner.pos < inner.end:
            opcode, length = _RECORD_HEAD.unpack(inner.take(_RECORD_HEAD.size))
            body = _Cursor(records, inner.pos, inner.pos + length)
            if body.end > inner.end:
                return None
            message = self._inner(body, opcode)
            if message is not None:
                out.append(message)
            inner.pos = body.end
        if self.result.chunks == 0:
            self.result.chunk_compression = compression
        return out

    def messages(self) -> Iterator[MessageRecord]:
        """Yield every recoverable message in file order; fill :attr:`result` on the way.

        Raises:
            BagError: If the file cannot be opened or does not start with the MCAP magic.
        """
        result = self.result
        try:
            stream = open(self.path, 'rb')
        except OSError as exc:
            raise BagError(f'cannot open {self.path}: {exc.strerror}') from None
        with stream:
            size = os.fstat(stream.fileno()).st_size
            result.file_size = size
            if size < len(MAGIC) or stream.read(len(MAGIC)) != MAGIC:
                raise BagError(f'{self.path} is not an MCAP file (no magic at its start)')
            with mmap.mmap(stream.fileno(), 0, access=mmap.ACCESS_READ) as buf:
                yield from self._walk(memoryview(buf))

    def _walk(self, buf: memoryview) -> Iterator[MessageRecord]:
        result = self.result
        pos = len(MAGIC)
        result.valid_bytes = pos
        size = len(buf)
        try:
            while True:
                if pos + _RECORD_HEAD.size > size:
                    result.problem = (f'truncated at byte {pos} of {size}'
                                      if pos < size else f'ends at byte {size} without a footer')
                    return
                opcode, length = _RECORD_HEAD.unpack_from(buf, pos)
                body_start = pos + _RECORD_HEAD.size
                if length > size - body_start:
                    result.problem = (f'truncated inside a record (opcode 0x{opcode:02x}) at '
                                      f'byte {pos} of {size}')
                    return
                cur = _Cursor(buf, body_start, body_start + length)
                try:
                    if opcode == _HEADER:
                        result.profile, result.library = cur.string(), cur.string()
                    elif opcode == _CHUNK:
                        messages = self._chunk(cur)
                        if messages is None:
                            result.bad_chunks += 1
                        else:
                            result.chunks += 1
                            result.messages += len(messages)
                            yield from messages
                    elif opcode in (_SCHEMA, _CHANNEL, _MESSAGE):
                        message = self._inner(cur, opcode)
                        if message is not None:
                            result.messages += 1
                            yield message
                    elif opcode == _DATA_END:
                        result.data_end = True
                except (IndexError, UnicodeDecodeError, struct.error):
                    result.problem = f'malformed record (opcode 0x{opcode:02x}) at byte {pos}'
                    return
                pos = body_start + length
                result.valid_bytes = pos
                if opcode == _FOOTER:
                    result.complete = bytes(buf[pos:pos + len(MAGIC)]) == MAGIC
                    if not result.complete:
                        result.problem = f'footer at byte {pos} is not followed by the magic'
                    return
        finally:
            del buf
