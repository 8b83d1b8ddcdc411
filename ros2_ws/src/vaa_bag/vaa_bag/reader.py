"""Read the messages of a rosbag2 bag (MCAP storage) as raw CDR bytes.

A small helper for tools and tests: it reads ``metadata.yaml`` for the list
of MCAP files (``.mcap``, or ``.mcap.zstd`` when rosbag2 file compression is
on) and yields every message of all of them in log-time order, using the
``mcap`` package (in stored order, the faster :mod:`mcap_scan`). A single
``.mcap`` file without a bag directory is read too (its summary gives the
topics). Times are integer nanoseconds.
"""

from __future__ import annotations

import contextlib
import heapq
import itertools
import os
import tempfile
from collections.abc import Collection, Iterator
from pathlib import Path
from typing import IO, Any, NamedTuple

from mcap.reader import make_reader

from vaa_bag.errors import BagError
from vaa_bag.mcap_scan import McapScanError, UnsupportedChunkError, scan_messages
from vaa_bag.metadata import read_metadata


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


def _reason(exc: Exception) -> str:
    """One-line text of an exception, its type name when it has no message."""
    text = ' '.join(str(exc).split())
    return text or type(exc).__name__


@contextlib.contextmanager
def open_mcap(path: Path) -> Iterator[IO[bytes]]:
    """Open an MCAP file for reading; a ``.zstd`` file is decompressed to a temporary file.

    Args:
        path: ``.mcap`` or ``.mcap.zstd`` file.

    Yields:
        A seekable binary stream of the MCAP data.

    Raises:
        BagError: If the file cannot be opened or decompressed.
    """
    try:
        stream = open(path, 'rb')
    except OSError as exc:
        raise BagError(f'cannot open {path}: {exc.strerror}') from None
    with stream:
        if path.suffix != '.zstd':
            yield stream
            return
        import zstandard

        with tempfile.TemporaryFile() as plain:
            try:
                zstandard.ZstdDecompressor().copy_stream(stream, plain)
            except zstandard.ZstdError as exc:
                raise BagError(f'{path} is not a valid zstd file: {_reason(exc)}') from None
            plain.seek(0)
            yield plain


def _file_messages(path: Path, types: dict[str, str], topics: Collection[str] | None,
                   start_ns: int | None, end_ns: int | None,
                   in_order: bool = True) -> Iterator[BagMessage]:
    """Yield the messages of one MCAP file (in log-time order); raise BagError if damaged.

    In stored order (``in_order`` False) the file is read by :mod:`mcap_scan`
    (about 7x faster than the ``mcap`` package's stream reader), except from
    a chunk compression it does not read (lz4), where the ``mcap`` package
    takes over.
    """
    done = 0
    if not in_order:
        with open_mcap(path) as stream:
            try:
                for message in scan_messages(stream, topics, start_ns, end_ns, types):
                    yield BagMessage(*message)
                    done += 1
                return
            except UnsupportedChunkError:
                pass
            except McapScanError as exc:
                raise BagError(f'{path} is corrupt or truncated: {exc} (try `vaa bag repair '
                               f'{path.parent}`)') from None
    with open_mcap(path) as stream:
        try:
            records = make_reader(stream).iter_messages(
                topics=list(topics) if topics is not None else None, start_time=start_ns,
                end_time=end_ns, log_time_order=in_order)
        except Exception as exc:  # mcap raises many types for damaged data
            raise BagError(f'{path} is not a readable MCAP file: {_reason(exc)}') from None
        while True:
            try:
                schema, channel, message = next(records)
            except StopIteration:
                return
            except Exception as exc:  # McapError, OSError, struct.error, zstd errors, ...
                raise BagError(f'{path} is corrupt or truncated: {_reason(exc)} (try `vaa bag '
                               f'repair {path.parent}`)') from None
            if done:               # already yielded by the scan before an lz4 chunk
                done -= 1
                continue
            type_name = schema.name if schema is not None else types.get(channel.topic, '')
            yield BagMessage(channel.topic, type_name, message.data, message.log_time,
                             message.publish_time)


def bag_files(bag: str | os.PathLike[str]) -> list[Path]:
    """Return the storage files of a bag: those listed in metadata.yaml, or the file itself.

    Args:
        bag: A bag directory, or one ``.mcap`` / ``.mcap.zstd`` file.

    Returns:
        The file paths, in the order metadata.yaml lists them.

    Raises:
        BagError: If the bag or its metadata is missing or invalid, or a listed file is missing.
    """
    bag = Path(bag)
    if bag.is_file():
        return [bag]
    info = read_metadata(bag)
    paths = [bag / Path(name).name for name in info['relative_file_paths']]
    for path in paths:
        if not path.is_file():
            raise BagError(f'{path} is listed in metadata.yaml but does not exist')
    return paths


def _topic_types(bag: Path) -> dict[str, str]:
    types: dict[str, str] = {}
    if bag.is_file():
        return types
    info: dict[str, Any] = read_metadata(bag)
    with contextlib.suppress(KeyError, TypeError):
        for entry in info.get('topics_with_message_count') or []:
            types[entry['topic_metadata']['name']] = entry['topic_metadata']['type']
    return types


def iter_messages(bag_dir: str | os.PathLike[str], topics: Collection[str] | None = None,
                  start_ns: int | None = None, end_ns: int | None = None,
                  in_order: bool = True) -> Iterator[BagMessage]:
    """Iterate over the messages of a bag, in log-time order across all its files.

    The directory and ``metadata.yaml`` are checked at once; a damaged MCAP
    file raises while iterating.

    Args:
        bag_dir: The bag directory (holding ``metadata.yaml``), or one ``.mcap`` file.
        topics: Only these topics (default all).
        start_ns: Only messages logged at or after this time [ns].
        end_ns: Only messages logged before this time [ns].
        in_order: False: in the order they are stored (file by file, chunk by
            chunk), for a reader that sorts them itself (``vaa replay`` sorts
            by header stamp): the mcap library's log-time merge then costs
            nothing (about a third of the reading time of a live bag).

    Returns:
        An iterator of ``(topic, type, cdr_bytes, log_time_ns, publish_time_ns)``
        tuples (:class:`BagMessage`).

    Raises:
        BagError: With a one-line reason, if the directory or ``metadata.yaml``
            is missing or invalid, a listed file is missing, or (while iterating)
            a file is corrupt.
    """
    bag = Path(bag_dir)
    paths = bag_files(bag)
    types = _topic_types(bag)
    files = [_file_messages(p, types, topics, start_ns, end_ns, in_order) for p in paths]
    if not in_order:
        return itertools.chain.from_iterable(files)
    return heapq.merge(*files, key=lambda m: m.log_time_ns)
