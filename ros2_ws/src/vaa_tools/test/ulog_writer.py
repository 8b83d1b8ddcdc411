"""A small writer of PX4 ULog files for the import tests, from the documented file format.

File: a 16-byte header ('ULog' 01 12 35, version, uint64 start time [us]),
then messages, each a 3-byte header (uint16 payload size, uint8 type) and
its payload: 'B' flag bits first, the definitions ('F' formats, 'I' info,
'P' parameters), then the data section ('A' subscriptions, 'D' data,
'L' log text). Fields are packed little-endian without implicit padding.
"""

from __future__ import annotations

import re
import struct
from collections.abc import Sequence

MAGIC = b'ULog\x01\x12\x35'
_CODES = {'int8_t': 'b', 'uint8_t': 'B', 'int16_t': 'h', 'uint16_t': 'H', 'int32_t': 'i',
          'uint32_t': 'I', 'int64_t': 'q', 'uint64_t': 'Q', 'float': 'f', 'double': 'd',
          'bool': '?', 'char': 'c'}
_FIELD = re.compile(r'^(?P<type>\w+)(\[(?P<n>\d+)\])? (?P<name>\w+)$')


def _message(kind: str, payload: bytes) -> bytes:
    return struct.pack('<HB', len(payload), ord(kind)) + payload


class ULogWriter:
    """Builds a ULog file in memory; :meth:`to_bytes` returns it."""

    def __init__(self, start_us: int = 0, version: int = 1):
        self._header = MAGIC + struct.pack('<BQ', version, start_us)
        self._definitions = bytearray()
        self._data = bytearray()
        self._formats: dict[str, list[tuple[str, int, str]]] = {}
        self._structs: dict[int, struct.Struct] = {}
        self._counts: dict[int, int] = {}
        self._next_id = 0

    def add_format(self, name: str, fields: Sequence[str]) -> None:
        """Define a message type: fields like ``'uint64_t timestamp'`` or ``'float[3] gyro_rad'``.

        A field's type may be another defined format (nested, flattened when packed).
        """
        parsed = []
        for text in fields:
            match = _FIELD.match(text)
            if match is None:
                raise ValueError(f'bad field {text!r}')
            parsed.append((match['type'], int(match['n'] or 0), match['name']))
        self._formats[name] = parsed
        self._definitions += _message('F', f'{name}:{";".join(fields)};'.encode())

    def _flat(self, name: str, prefix: str = '') -> list[tuple[str, int, str]]:
        """(struct code, value count, field name) of every flattened field of a format."""
        out = []
        for type_name, count, field in self._formats[name]:
            if type_name in _CODES:
                code = _CODES[type_name]
                if code == 'c' and count:
                    out.append((f'{count}s', 1, prefix + field))
                else:
                    out.append((code * max(count, 1), max(count, 1), prefix + field))
            else:
                for i in range(max(count, 1)):
                    out.extend(self._flat(type_name, f'{prefix}{field}[{i}].'))
        return out

    def add_info(self, type_name: str, key: str, value: object) -> None:
        """An 'I' message: ``type_name`` like ``'char[8]'``, ``'uint32_t'`` or ``'int32_t'``."""
        key_bytes = f'{type_name} {key}'.encode()
        if type_name.startswith('char'):
            body = str(value).encode()
        else:
            body = struct.pack('<' + _CODES[type_name], value)
        self._definitions += _message('I', bytes([len(key_bytes)]) + key_bytes + body)

    def add_parameter(self, name: str, value: float | int) -> None:
        """A 'P' message: an int32_t for Python ints, else a float."""
        type_name = 'int32_t' if isinstance(value, int) else 'float'
        key = f'{type_name} {name}'.encode()
        body = struct.pack('<' + _CODES[type_name], value)
        self._definitions += _message('P', bytes([len(key)]) + key + body)

    def subscribe(self, name: str, multi_id: int = 0) -> int:
        """An 'A' message in the data section; returns the message id for :meth:`add_data`."""
        msg_id = self._next_id
        self._next_id += 1
        fields = self._flat(name)
        while fields and fields[-1][2].startswith('_padding'):
            fields.pop()                  # PX4 does not log the padding at the end of a message
        self._structs[msg_id] = struct.Struct('<' + ''.join(code for code, _, _ in fields))
        self._counts[msg_id] = sum(n for _, n, _ in fields)
        self._data += _message('A', struct.pack('<BH', multi_id, msg_id) + name.encode())
        return msg_id

    def add_data(self, msg_id: int, values: Sequence[object]) -> None:
        """A 'D' message with the flattened field values in format order.

        Values of the trailing padding fields may be given; they are not written.
        """
        packed = self._structs[msg_id].pack(*values[:self._counts[msg_id]])
        self._data += _message('D', struct.pack('<H', msg_id) + packed)

    def add_many(self, msg_id: int, rows: Sequence[Sequence[object]]) -> None:
        """Many 'D' messages of one subscription (rows of flattened values)."""
        packer, count = self._structs[msg_id], self._counts[msg_id]
        head = struct.pack('<HBH', packer.size + 2, ord('D'), msg_id)
        self._data += b''.join(head + packer.pack(*row[:count]) for row in rows)

    def add_text(self, level: int, t_us: int, text: str) -> None:
        """An 'L' (logged string) message."""
        self._data += _message('L', struct.pack('<BQ', level, t_us) + text.encode())

    def to_bytes(self) -> bytes:
        """The whole file."""
        flags = _message('B', bytes(16) + struct.pack('<3Q', 0, 0, 0))
        return self._header + flags + bytes(self._definitions) + bytes(self._data)
