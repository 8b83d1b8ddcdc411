"""Fast CDR serialisation of fixed-layout ROS messages from flat value tuples.

Building an rclpy message object and calling ``serialize_message`` costs
20-60 us for a message such as ``vaa_msgs/SimTruth``; a batch simulation
writes about 1200 messages per simulated second. A :class:`CdrPacker`
compiles a message type whose strings are constants (``header.frame_id``)
and whose arrays have fixed sizes into one ``struct.Struct``; packing a
flat tuple of values then costs about a microsecond and yields the bytes
rclpy would produce (classic CDR, little endian, encapsulation ``00 01 00
00``, each primitive aligned to its size from the end of that header).
Padding bytes are zero. Tests check the output against rclpy.
"""

from __future__ import annotations

import importlib
import re
import struct
from collections.abc import Mapping, Sequence
from typing import Any

_PRIMITIVES: dict[str, tuple[str, int]] = {
    'boolean': ('?', 1), 'octet': ('B', 1), 'uint8': ('B', 1), 'int8': ('b', 1),
    'char': ('B', 1), 'byte': ('B', 1),
    'uint16': ('H', 2), 'int16': ('h', 2), 'uint32': ('I', 4), 'int32': ('i', 4),
    'uint64': ('Q', 8), 'int64': ('q', 8), 'float': ('f', 4), 'double': ('d', 8),
}
_ARRAY = re.compile(r'^(?P<base>[\w/]+)\[(?P<n>\d+)\]$')
_ENCAPSULATION = b'\x00\x01\x00\x00'


def stamp_parts(t: float) -> tuple[int, int]:
    """Seconds -> (sec, nanosec) of a builtin_interfaces/Time, rounded to the nanosecond."""
    ns = int(round(t * 1e9))
    return ns // 1_000_000_000, ns % 1_000_000_000


class CdrLayoutError(ValueError):
    """The message type cannot be packed with a fixed layout (e.g. a sequence field)."""


def message_class(type_name: str) -> Any:
    """The generated class of a message type ``pkg/msg/Type`` (or ``pkg/Type``).

    Raises:
        ImportError, AttributeError: the package or the type is not installed.
    """
    pkg, _, name = type_name.replace('/msg/', '/').partition('/')
    return getattr(importlib.import_module(f'{pkg}.msg'), name)


class CdrPacker:
    """Packs one message type with constant strings into CDR bytes.

    Args:
        msg_type: A generated message class or ``'pkg/msg/Type'``.
        constants: Values of string fields by dotted path (e.g.
            ``{'header.frame_id': 'map'}``); every string field must be given.
            Missing strings are an error so that nothing is silently empty.

    Attributes:
        fields: Dotted paths of the values ``pack`` expects, in order;
            fixed arrays appear once with their length, e.g. ``('current', 4)``.
    """

    def __init__(self, msg_type: Any, constants: Mapping[str, str] | None = None):
        """Compile the layout."""
        cls = message_class(msg_type) if isinstance(msg_type, str) else msg_type
        self.msg_class = cls
        self._constants = dict(constants or {})
        self._fmt: list[str] = []
        self._offset = 0
        self._seen_strings: set[str] = set()
        self.fields: list[tuple[str, int]] = []
        self._compile(cls, '')
        unused = set(self._constants) - self._seen_strings
        if unused:
            raise CdrLayoutError(f'constants for unknown string fields: {sorted(unused)}')
        self._struct = struct.Struct('<' + ''.join(self._fmt))
        self.size = 4 + self._struct.size
        # Packing plan: runs of caller values and the constant strings between them.
        self._plan: list[tuple[int, tuple[Any, ...]]] = []
        run = 0
        for path, count in self.fields:
            if count == -1:
                data = self._constants[path].encode('utf-8') + b'\x00'
                self._plan.append((run, (len(data), data)))
                run = 0
            else:
                run += count
        self._plan.append((run, ()))
        self.value_count = sum(n for n, _ in self._plan)

    def _align(self, size: int) -> None:
        pad = (-self._offset) % size
        if pad:
            self._fmt.append(f'{pad}x')
            self._offset += pad

    def _compile(self, cls: Any, prefix: str) -> None:
        for name, type_str in cls.get_fields_and_field_types().items():
            path = prefix + name
            match = _ARRAY.match(type_str)
            base, count = (match['base'], int(match['n'])) if match else (type_str, 1)
            if base.startswith('sequence<') or type_str.startswith('sequence<'):
                raise CdrLayoutError(f'{path}: sequences have no fixed layout')
            if base in _PRIMITIVES:
                code, size = _PRIMITIVES[base]
                self._align(size)
                self._fmt.append(f'{count}{code}' if count > 1 else code)
                self._offset += size * count
                self.fields.append((path, count))
            elif base == 'string':
                if count != 1 or path not in self._constants:
                    raise CdrLayoutError(f'{path}: string fields need a constant value')
                data = self._constants[path].encode('utf-8') + b'\x00'
                self._seen_strings.add(path)
                self._align(4)
                self._fmt.append(f'I{len(data)}s')
                self.fields.append((path, -1))          # -1: filled in from the constant
                self._offset += 4 + len(data)
            elif '/' in base:
                sub = message_class(base)
                for _ in range(count):
                    self._compile(sub, path + '.')
            else:
                raise CdrLayoutError(f'{path}: unsupported type {type_str!r}')

    def value_slots(self) -> list[str]:
        """Dotted paths of the values ``pack`` expects (arrays expanded as ``name[i]``)."""
        out = []
        for path, count in self.fields:
            if count == -1:
                continue
            out.extend([path] if count == 1 else [f'{path}[{i}]' for i in range(count)])
        return out

    def pack(self, values: Sequence[Any]) -> bytes:
        """CDR bytes (with the encapsulation header) from the flat value sequence."""
        if len(values) != self.value_count:
            raise CdrLayoutError(f'{self.msg_class.__name__}: expected {self.value_count} values, '
                                 f'got {len(values)}')
        if len(self._plan) == 1:
            return _ENCAPSULATION + self._struct.pack(*values)
        args: list[Any] = []
        i = 0
        for run, constant in self._plan:
            args.extend(values[i:i + run])
            args.extend(constant)
            i += run
        return _ENCAPSULATION + self._struct.pack(*args)


class CdrUnpacker:
    """Reads the numeric fields of one message type out of its CDR bytes.

    The counterpart of :class:`CdrPacker` for subscribers that take raw
    messages: one ``struct.unpack_from`` per run of fixed fields instead of
    rclpy's conversion into nested Python message objects (about 1-2 us
    against 40 us for ``sensor_msgs/Imu`` and 67 us for
    ``vaa_msgs/EstimatorState``, measured with ``timeit``). String fields
    (``header.frame_id``) may have any length: they are skipped, and the
    alignment of what follows is taken from where they end. Sequences are
    not supported (:class:`CdrLayoutError`).

    Attributes:
        slots: dotted paths of the values ``unpack`` returns, in order
            (arrays expanded as ``name[i]``); ``index(path)`` finds one.
    """

    def __init__(self, msg_type: Any):
        """Compile the layout (per alignment phase, lazily)."""
        cls = message_class(msg_type) if isinstance(msg_type, str) else msg_type
        self.msg_class = cls
        #: runs of fixed fields [(code, size, count)], with None between runs for a string
        self._segments: list[list[tuple[str, int, int]] | None] = [[]]
        self.slots: list[str] = []
        self._walk(cls, '')
        self._index = {path: i for i, path in enumerate(self.slots)}
        self._structs: dict[tuple[int, int], struct.Struct] = {}

    def _walk(self, cls: Any, prefix: str) -> None:
        for name, type_str in cls.get_fields_and_field_types().items():
            path = prefix + name
            match = _ARRAY.match(type_str)
            base, count = (match['base'], int(match['n'])) if match else (type_str, 1)
            if base.startswith('sequence<') or type_str.startswith('sequence<'):
                raise CdrLayoutError(f'{path}: sequences have no fixed layout')
            if base in _PRIMITIVES:
                code, size = _PRIMITIVES[base]
                self._segments[-1].append((code, size, count))
                self.slots.extend([path] if count == 1 else [f'{path}[{i}]' for i in range(count)])
            elif base == 'string' and count == 1:
                self._segments.extend([None, []])
            elif '/' in base:
                sub = message_class(base)
                for i in range(count):
                    self._walk(sub, path + (f'[{i}].' if count > 1 else '.'))
            else:
                raise CdrLayoutError(f'{path}: unsupported type {type_str!r}')

    def index(self, path: str) -> int:
        """Position of ``path`` (e.g. ``'header.stamp.sec'``) in ``unpack``'s tuple."""
        return self._index[path]


    def _struct(self, segment: int, offset: int) -> struct.Struct:
        key = (segment, offset % 8)
        compiled = self._structs.get(key)
        if compiled is None:
            fmt, pos = ['<'], offset
            for code, size, count in self._segments[segment] or ():
                pad = (-pos) % size
                if pad:
                    fmt.append(f'{pad}x')
                fmt.append(f'{count}{code}' if count > 1 else code)
                pos += pad + size * count
            compiled = self._structs[key] = struct.Struct(''.join(fmt))
        return compiled

    def unpack(self, data: bytes) -> tuple:
        """The numeric values of one serialized message (with its encapsulation header)."""
        if data[:4] != _ENCAPSULATION:
            raise CdrLayoutError('not little-endian classic CDR (encapsulation 00 01 00 00)')
        values: list[Any] = []
        offset = 0                                  # from the end of the encapsulation header
        for i, segment in enumerate(self._segments):
            if segment is None:                     # a string: length, bytes (with the NUL)
                offset += (-offset) % 4
                (length,) = struct.unpack_from('<I', data, 4 + offset)
                offset += 4 + length
                continue
            compiled = self._struct(i, offset)
            values.extend(compiled.unpack_from(data, 4 + offset))
            offset += compiled.size
        return tuple(values)


def indices(unpacker: CdrUnpacker, *paths: str) -> tuple[int, ...]:
    """Positions of several dotted paths in ``unpacker.unpack``'s tuple."""
    return tuple(unpacker.index(p) for p in paths)
