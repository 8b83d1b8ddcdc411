"""A small writer of ArduPilot DataFlash (``.bin``) logs for the import tests.

Format: a stream of messages, each ``A3 95 <type>`` then the fields packed
little-endian without padding. Type 0x80 (FMT, 89 bytes) defines a type:
``Type`` (uint8), ``Length`` (uint8, the whole message with its 3 head
bytes), ``Name`` (char[4]), ``Format`` (char[16], one character per field)
and ``Columns`` (char[64], comma separated). The first message defines FMT
itself. Scaled characters are written as integers: ``c``/``C`` int16/uint16
x 100, ``e``/``E`` int32/uint32 x 100, ``L`` int32 x 1e7 (latitude and
longitude in degrees).
"""

from __future__ import annotations

import struct
from collections.abc import Sequence

HEAD = b'\xa3\x95'
FMT_TYPE = 0x80
_CODES = {'b': 'b', 'B': 'B', 'h': 'h', 'H': 'H', 'i': 'i', 'I': 'I', 'f': 'f', 'd': 'd',
          'n': '4s', 'N': '16s', 'Z': '64s', 'c': 'h', 'C': 'H', 'e': 'i', 'E': 'I', 'L': 'i',
          'M': 'B', 'q': 'q', 'Q': 'Q'}
_SCALE = {'c': 100.0, 'C': 100.0, 'e': 100.0, 'E': 100.0, 'L': 1e7}


class DataFlashWriter:
    """Builds a DataFlash log in memory; :meth:`to_bytes` returns it."""

    def __init__(self) -> None:
        self._out = bytearray()
        self._types: dict[str, tuple[int, str, struct.Struct]] = {}
        self._next = 0x81
        self._define(FMT_TYPE, 'FMT', 'BBnNZ', 'Type,Length,Name,Format,Columns')

    def _define(self, type_id: int, name: str, fmt: str, columns: str) -> None:
        packer = struct.Struct('<' + ''.join(_CODES[c] for c in fmt))
        length = 3 + packer.size
        self._types[name] = (type_id, fmt, packer)
        fmt_packer = self._types['FMT'][2] if 'FMT' in self._types else packer
        self._out += HEAD + bytes([FMT_TYPE]) + fmt_packer.pack(
            type_id, length, name.encode(), fmt.encode(), columns.encode())

    def define(self, name: str, fmt: str, columns: str) -> None:
        """Define a message type (a FMT message), e.g. ``('IMU', 'QBffffff', 'TimeUS,I,...')``."""
        if len(fmt) != len(columns.split(',')):
            raise ValueError(f'{name}: {len(fmt)} format characters for '
                             f'{len(columns.split(","))} columns')
        self._define(self._next, name, fmt, columns)
        self._next += 1

    def _pack(self, name: str, values: Sequence[object]) -> bytes:
        type_id, fmt, packer = self._types[name]
        packed = []
        for code, value in zip(fmt, values, strict=True):
            if code in _SCALE:
                value = int(round(float(value) * _SCALE[code]))   # type: ignore[arg-type]
            elif code in 'nNZ' and isinstance(value, str):
                value = value.encode()
            packed.append(value)
        return HEAD + bytes([type_id]) + packer.pack(*packed)

    def write(self, name: str, *values: object) -> None:
        """One message of a defined type, values in column order (scaled ones in their units)."""
        self._out += self._pack(name, values)

    def write_many(self, name: str, rows: Sequence[Sequence[object]]) -> None:
        """Many messages of one type."""
        self._out += b''.join(self._pack(name, row) for row in rows)

    def to_bytes(self) -> bytes:
        """The whole log."""
        return bytes(self._out)
