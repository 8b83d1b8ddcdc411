"""A fast sequential scan of the messages in an MCAP file, in stored order.

Why not the ``mcap`` package here: its stream reader builds a record object
and reads every field through a small stream wrapper. This reads each
top-level record's bytes once and takes every message out of a chunk with
one ``struct.unpack_from``: every message of a 60 s ``vaa sim --stack paper``
figure-eight bag (98 825) in 0.07 s against 0.53 s for
``make_reader(f).iter_messages(log_time_order=False)`` (best of 3, 2026-12-18;
0.7 against 5.4 us per message). The ``mcap`` package stays
the reader of everything else (log-time order, summaries, the tests'
independent checks of what the writer writes).

What it reads (MCAP specification, version 0; integers little endian):
Schema and Channel records (topic and type names), Message records, and
Chunks (uncompressed or zstd; their inner Schema, Channel and Message
records). Everything else is skipped by its length. It stops at DataEnd or
the Footer. CRCs are not checked (as the ``mcap`` package's default reader).
A chunk compressed otherwise (lz4) raises :class:`UnsupportedChunkError` before
any message is yielded from it, so a caller can read the file another way.
"""

from __future__ import annotations

import struct
from collections.abc import Collection, Iterator
from typing import IO

MAGIC = b'\x89MCAP0\r\n'
_SCHEMA, _CHANNEL, _MESSAGE, _CHUNK, _DATA_END, _FOOTER = 0x03, 0x04, 0x05, 0x06, 0x0F, 0x02

_RECORD = struct.Struct('<BQ')                # opcode, content length
_MESSAGE_FIELDS = struct.Struct('<HIQQ')       # channel, sequence, log time, publish time
_CHUNK_HEAD = struct.Struct('<QQQI')          # start, end, uncompressed size, crc
_U16, _U32, _U64 = struct.Struct('<H'), struct.Struct('<I'), struct.Struct('<Q')


class McapScanError(ValueError):
    """The data is not a complete MCAP file (truncated or damaged); the text says where."""


class UnsupportedChunkError(McapScanError):
    """A chunk uses a compression this scanner does not read."""


def _string(buf: bytes, pos: int) -> tuple[str, int]:
    (n,) = _U32.unpack_from(buf, pos)
    end = pos + 4 + n
    if end > len(buf):
        raise McapScanError('a string runs past the end of its record')
    return buf[pos + 4:end].decode('utf-8'), end


class _Scanner:
    def __init__(self, topics: Collection[str] | None, start_ns: int | None,
                 end_ns: int | None) -> None:
        self.topics = set(topics) if topics is not None else None
        self.start_ns = start_ns
        self.end_ns = end_ns
        self.schemas: dict[int, str] = {}
        self.channels: dict[int, tuple[str, int]] = {}     # id -> (topic, schema id)
        self.wanted: dict[int, tuple[str, str] | None] = {}   # id -> (topic, type) or None
        self._zstd = None

    def schema(self, buf: bytes, pos: int) -> None:
        (sid,) = _U16.unpack_from(buf, pos)
        self.schemas[sid] = _string(buf, pos + 2)[0]
        self.wanted.clear()

    def channel(self, buf: bytes, pos: int) -> None:
        cid, sid = struct.unpack_from('<HH', buf, pos)
        self.channels[cid] = (_string(buf, pos + 4)[0], sid)
        self.wanted.pop(cid, None)

    def _target(self, cid: int, types: dict[str, str]) -> tuple[str, str] | None:
        try:
            return self.wanted[cid]
        except KeyError:
            pass
        if cid not in self.channels:
            raise McapScanError(f'a message refers to channel {cid}, which was never defined')
        topic, sid = self.channels[cid]
        target = None
        if self.topics is None or topic in self.topics:
            target = (topic, self.schemas.get(sid, '') if sid else types.get(topic, ''))
        self.wanted[cid] = target
        return target

    def messages(self, buf: bytes, pos: int, end: int, types: dict[str, str]
                 ) -> Iterator[tuple[str, str, bytes, int, int]]:
        """The messages among the records in ``buf[pos:end]`` (a chunk's or one record)."""
        unpack_record, unpack_message = _RECORD.unpack_from, _MESSAGE_FIELDS.unpack_from
        start_ns, end_ns = self.start_ns, self.end_ns
        while pos < end:
            if pos + 9 > end:
                raise McapScanError('a record header runs past the end of its chunk')
            opcode, length = unpack_record(buf, pos)
            body, pos = pos + 9, pos + 9 + length
            if pos > end:
                raise McapScanError('a record runs past the end of its chunk')
            if opcode == _MESSAGE:
                cid, _seq, log, pub = unpack_message(buf, body)
                target = self._target(cid, types)
                if (target is None or (start_ns is not None and log < start_ns)
                        or (end_ns is not None and log >= end_ns)):
                    continue
                yield target[0], target[1], buf[body + 22:pos], log, pub
            elif opcode == _CHANNEL:
                self.channel(buf, body)
            elif opcode == _SCHEMA:
                self.schema(buf, body)

    def chunk_records(self, content: bytes) -> bytes:
        """The uncompressed records of a Chunk record's content."""
        _start, _end, size, _crc = _CHUNK_HEAD.unpack_from(content, 0)
        compression, pos = _string(content, 28)
        (n,) = _U64.unpack_from(content, pos)
        data = content[pos + 8:pos + 8 + n]
        if len(data) != n:
            raise McapScanError('a chunk is shorter than its header says')
        if compression == '':
            return data
        if compression != 'zstd':
            raise UnsupportedChunkError(f'chunk compression {compression!r} is not read here')
        if self._zstd is None:
            import zstandard

            self._zstd = zstandard.ZstdDecompressor()
        try:
            out = self._zstd.decompress(data, max_output_size=size)
        except Exception as exc:  # zstandard.ZstdError
            raise McapScanError(f'a zstd chunk does not decompress: {exc}') from None
        if len(out) != size:
            raise McapScanError('a chunk decompresses to another size than its header says')
        return out


def scan_messages(stream: IO[bytes], topics: Collection[str] | None = None,
                  start_ns: int | None = None, end_ns: int | None = None,
                  types: dict[str, str] | None = None
                  ) -> Iterator[tuple[str, str, bytes, int, int]]:
    """Yield ``(topic, type, cdr bytes, log time ns, publish time ns)`` in stored order.

    Args:
        stream: A binary stream positioned at the start of an MCAP file.
        topics: Only these topics (default all).
        start_ns: Only messages logged at or after this time [ns].
        end_ns: Only messages logged before this time [ns].
        types: Type names of topics whose channel has no schema (schema id 0).

    Raises:
        McapScanError: If the data is not MCAP, or ends or breaks before the
            DataEnd record (after yielding what came before).
        UnsupportedChunkError: At a chunk compressed with something other than zstd.
    """
    if stream.read(8) != MAGIC:
        raise McapScanError('no MCAP magic at the start of the file')
    scanner = _Scanner(topics, start_ns, end_ns)
    types = types or {}
    read = stream.read
    while True:
        head = read(9)
        if len(head) < 9:
            raise McapScanError('the file ends before its DataEnd record (truncated)')
        opcode, length = _RECORD.unpack(head)
        if opcode in (_DATA_END, _FOOTER):
            return
        content = read(length)
        if len(content) < length:
            raise McapScanError('the file ends inside a record (truncated)')
        try:
            if opcode == _CHUNK:
                records = scanner.chunk_records(content)
                yield from scanner.messages(records, 0, len(records), types)
            elif opcode in (_MESSAGE, _CHANNEL, _SCHEMA):
                yield from scanner.messages(head + content, 0, 9 + length, types)
        except struct.error as exc:
            raise McapScanError(f'a record is shorter than its fields: {exc}') from None
