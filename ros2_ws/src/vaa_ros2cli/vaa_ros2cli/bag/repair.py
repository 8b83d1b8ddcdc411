"""``vaa bag repair DIR`` (and ``ros2 bag reindex DIR``): make a damaged bag readable again.

What a recorder killed with SIGKILL (or a crash, or a full disk) leaves: an
MCAP file without summary and footer, maybe a half-written last chunk, and a
``metadata.yaml`` that is missing or lists fewer files than exist. This
reads every MCAP file of the directory (``<name>_N.mcap`` and
``<name>_N.mcap.zstd``, in N order):

* a complete file (valid summary and footer) is kept as it is;
* a damaged one is walked front to back (:class:`vaa_bag.McapWalker`)
  and rewritten as a valid MCAP file holding every message of every complete
  chunk, with the same channels, schemas, QoS metadata, times and sequence
  numbers (written beside it, then renamed over it; ``keep_damaged`` keeps
  the original as ``<file>.damaged``);

then regenerates ``metadata.yaml`` (version 9) from what the files hold,
keeping ``custom_data`` of the old one if it is readable. Pure: no ROS.
"""

from __future__ import annotations

import contextlib
import os
import re
import tempfile
from collections.abc import Iterator
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import yaml
from mcap.reader import make_reader

from vaa_bag import BagError, FileStats, McapWalker, TopicStats
from vaa_bag.mcap_file import McapFileWriter
from vaa_bag.metadata import build_metadata, write_metadata
from vaa_bag.writer import DEFAULT_CHUNK_SIZE, LIBRARY, compress_file

_INDEX = re.compile(r'_(\d+)\.mcap(?:\.zstd)?$')
_TEMP_SUFFIXES = ('.partial', '.repairing', '.damaged')


@dataclass
class FileReport:
    """What repair found and did for one file.

    Attributes:
        name: File name in the bag directory.
        status: ``complete`` (kept), ``rewritten``, ``unreadable`` (left out) or ``skipped``.
        messages: Messages the file holds after repair.
        detail: One line saying why (truncation point, chunks recovered...).
    """

    name: str
    status: str
    messages: int = 0
    detail: str = ''


@dataclass
class RepairReport:
    """The outcome of :func:`repair_bag`.

    Attributes:
        bag: The bag directory.
        files: One report per MCAP file found.
        topics: The topics of the regenerated metadata.
        metadata: The regenerated ``rosbag2_bagfile_information`` (None if nothing usable).
        dry_run: Whether nothing was written.
    """

    bag: Path
    files: list[FileReport] = field(default_factory=list)
    topics: list[TopicStats] = field(default_factory=list)
    metadata: dict[str, Any] | None = None
    dry_run: bool = False

    @property
    def messages(self) -> int:
        """Messages recovered in all files."""
        return sum(f.messages for f in self.files if f.status in ('complete', 'rewritten'))

    def lines(self) -> list[str]:
        """The human-readable report, one line per file and a closing total."""
        out = [f'vaa bag repair: {self.bag}']
        for f in self.files:
            out.append(f'  {f.name}: {f.status}, {f.messages} messages' + (
                f'; {f.detail}' if f.detail else ''))
        usable = [f for f in self.files if f.status in ('complete', 'rewritten')]
        if self.metadata is None:
            out.append('No readable MCAP data found; metadata.yaml not written.')
        else:
            verb = 'would write' if self.dry_run else 'wrote'
            out.append(f'Recovered {self.messages} messages on {len(self.topics)} topics in '
                       f'{len(usable)} file(s); {verb} {self.bag / "metadata.yaml"}')
        return out


def _file_order(path: Path) -> tuple[int, str]:
    match = _INDEX.search(path.name)
    return (int(match.group(1)) if match else 1 << 30, path.name)


def find_mcap_files(bag_dir: Path) -> tuple[list[Path], list[FileReport]]:
    """List the bag's MCAP files in split order.

    A file present both plain and ``.zstd`` is taken once: the compressed one,
    which is renamed into place only when complete.

    Returns:
        The files to use, and reports of the files skipped.
    """
    candidates = [p for p in bag_dir.iterdir() if p.is_file()
                  and (p.name.endswith('.mcap') or p.name.endswith('.mcap.zstd'))
                  and not p.name.endswith(_TEMP_SUFFIXES)]
    names = {p.name for p in candidates}
    chosen, skipped = [], []
    for path in sorted(candidates, key=_file_order):
        if path.suffix == '.mcap' and f'{path.name}.zstd' in names:
            skipped.append(FileReport(path.name, 'skipped', 0,
                                      f'{path.name}.zstd holds the same data'))
            continue
        chosen.append(path)
    return chosen, skipped


@contextlib.contextmanager
def _plain_copy(path: Path) -> Iterator[Path]:
    """Yield a plain MCAP path for ``path``: itself, or a decompressed copy of a ``.zstd``."""
    if path.suffix != '.zstd':
        yield path
        return
    import zstandard

    with tempfile.TemporaryDirectory() as tmp:
        plain = Path(tmp) / path.name[:-len('.zstd')]
        with open(path, 'rb') as source, open(plain, 'wb') as sink:
            reader = zstandard.ZstdDecompressor().stream_reader(source)
            with contextlib.suppress(zstandard.ZstdError):  # keep what a cut file yields
                while block := reader.read(1 << 20):
                    sink.write(block)
        yield plain


def _qos(text: str | None) -> list[dict[str, Any]]:
    try:
        value = yaml.safe_load(text) if text else []
    except yaml.YAMLError:
        return []
    return value if isinstance(value, list) else []


class _TopicTable:
    """Topics of the whole bag, in order of first appearance, with counts."""

    def __init__(self) -> None:
        self.topics: dict[str, TopicStats] = {}

    def add(self, topic: str, type_name: str, metadata: dict[str, str], count: int) -> None:
        entry = self.topics.get(topic)
        if entry is None:
            entry = self.topics[topic] = TopicStats(
                topic, type_name, _qos(metadata.get('offered_qos_profiles')),
                metadata.get('topic_type_hash', ''))
        entry.message_count += count


def _complete_summary(path: Path):
    """The mcap summary of a complete file, or None if it has none or is damaged."""
    try:
        with open(path, 'rb') as stream:
            summary = make_reader(stream).get_summary()
    except Exception:  # mcap raises many types for damaged data
        return None
    if summary is None or summary.statistics is None:
        return None
    return summary


def _keep(path: Path, name: str, table: _TopicTable) -> tuple[FileStats, FileReport] | None:
    summary = _complete_summary(path)
    if summary is None:
        return None
    stats = summary.statistics
    for channel_id, channel in sorted(summary.channels.items()):
        schema = summary.schemas.get(channel.schema_id)
        table.add(channel.topic, schema.name if schema else '', dict(channel.metadata),
                  stats.channel_message_counts.get(channel_id, 0))
    return (FileStats(name, stats.message_start_time, stats.message_end_time,
                      stats.message_count),
            FileReport(name, 'complete', stats.message_count, 'kept as it is'))


def _rewrite(path: Path, target: Path, name: str,
             table: _TopicTable) -> tuple[FileStats, FileReport]:
    """Walk ``path`` and write what it holds as a valid MCAP file ``target``.

    Raises:
        BagError: If ``path`` is not an MCAP file at all.
    """
    walker = McapWalker(path)
    result = walker.result
    file_stats = FileStats(name)
    counts: dict[int, int] = {}
    with open(target, 'wb') as stream:
        out: McapFileWriter | None = None
        schema_ids: dict[int, int] = {}
        channel_ids: dict[int, int] = {}

        def channel(old: int) -> int:
            new = channel_ids.get(old)
            if new is None:
                record = result.channels[old]
                schema = result.schemas.get(record.schema_id)
                new_schema = 0
                if schema is not None:
                    new_schema = schema_ids.get(schema.id, 0)
                    if not new_schema:
                        new_schema = schema_ids[schema.id] = out.register_schema(
                            schema.name, schema.encoding, schema.data)
                new = channel_ids[old] = out.register_channel(
                    record.topic, record.message_encoding, new_schema, record.metadata)
            return new

        for message in walker.messages():
            if out is None:
                compression = 'zstd' if result.chunk_compression == 'zstd' else None
                out = McapFileWriter(stream, DEFAULT_CHUNK_SIZE, compression)
                out.start(result.profile or 'ros2', result.library or LIBRARY)
            out.add_message(channel(message.channel_id), message.log_time, message.data,
                            message.publish_time, message.sequence)
            counts[message.channel_id] = counts.get(message.channel_id, 0) + 1
            file_stats.add(message.log_time)
        if out is None:
            out = McapFileWriter(stream, DEFAULT_CHUNK_SIZE, None)
            out.start(result.profile or 'ros2', result.library or LIBRARY)
        for old in sorted(result.channels):
            channel(old)
        out.finish()
    for old, record in sorted(result.channels.items()):
        schema = result.schemas.get(record.schema_id)
        table.add(record.topic, schema.name if schema else '', record.metadata,
                  counts.get(old, 0))
    lost = result.file_size - result.valid_bytes
    why = result.problem or 'summary missing or damaged'
    detail = (f'{why}: recovered {result.chunks} complete chunk(s)'
              + (f', skipped {result.bad_chunks} corrupt chunk(s)' if result.bad_chunks else '')
              + (f', dropped the last {lost} bytes (an incomplete record)' if lost else ''))
    return file_stats, FileReport(name, 'rewritten', file_stats.message_count, detail)


def _old_metadata(bag_dir: Path) -> dict[str, Any]:
    try:
        info = yaml.safe_load((bag_dir / 'metadata.yaml').read_text(encoding='utf-8'))
        info = info['rosbag2_bagfile_information']
    except (OSError, UnicodeDecodeError, yaml.YAMLError, TypeError, KeyError):
        return {}
    return info if isinstance(info, dict) else {}


def repair_bag(bag_dir: str | os.PathLike[str], dry_run: bool = False,
               keep_damaged: bool = False) -> RepairReport:
    """Recover every readable message of a bag directory and regenerate its metadata.yaml.

    Args:
        bag_dir: The bag directory.
        dry_run: Only report; write nothing.
        keep_damaged: Keep each damaged original as ``<file>.damaged``.

    Returns:
        The :class:`RepairReport` (``metadata`` is None when no file was usable).

    Raises:
        BagError: If ``bag_dir`` is not a directory or holds no MCAP file.
    """
    bag = Path(bag_dir)
    if not bag.is_dir():
        raise BagError(f'{bag} is not a bag directory')
    paths, skipped = find_mcap_files(bag)
    if not paths:
        raise BagError(f'{bag} holds no .mcap file')
    report = RepairReport(bag, dry_run=dry_run)
    table = _TopicTable()
    files: list[FileStats] = []
    for path in paths:
        with _plain_copy(path) as plain:
            kept = _keep(plain, path.name, table)
            if kept is not None:
                files.append(kept[0])
                report.files.append(kept[1])
                continue
            with tempfile.TemporaryDirectory(dir=bag) as tmp:
                target = Path(tmp) / plain.name
                try:
                    stats, file_report = _rewrite(plain, target, path.name, table)
                except BagError as exc:
                    report.files.append(FileReport(path.name, 'unreadable', 0,
                                                   f'{exc}; left out'))
                    continue
                if not dry_run:
                    if keep_damaged:
                        os.replace(path, path.with_name(path.name + '.damaged'))
                    if path.suffix == '.zstd':
                        compressed = compress_file(target)
                        os.replace(compressed, path)
                    else:
                        os.replace(target, path)
                files.append(stats)
                report.files.append(file_report)
    report.files.extend(skipped)
    if not files:
        return report
    old = _old_metadata(bag)
    all_zstd = all(f.path.endswith('.zstd') for f in files)
    if not all_zstd and any(f.path.endswith('.zstd') for f in files):
        # File compression was on (the open file is plain until finished): compress the
        # plain ones too, as metadata.yaml can only say that all files are compressed.
        for stats in files:
            if not stats.path.endswith('.zstd'):
                for file_report in report.files:
                    if file_report.name == stats.path:
                        file_report.detail += ('; ' if file_report.detail else '') + (
                            'compressed (zstd) like the other files')
                if not dry_run:
                    compress_file(bag / stats.path)
                stats.path += '.zstd'
        all_zstd = True
    custom = old.get('custom_data')
    report.topics = list(table.topics.values())
    report.metadata = build_metadata(
        report.topics, files, compression_format='zstd' if all_zstd else '',
        compression_mode='FILE' if all_zstd else '',
        custom_data=custom if isinstance(custom, dict) else None)
    if not dry_run:
        write_metadata(bag, report.metadata)
    report.metadata = report.metadata['rosbag2_bagfile_information']
    return report
