"""Message and value text as ros2cli prints it (pure: the generated class API only).

* :func:`message_to_yaml`: what ``ros2 topic echo`` prints per message (block YAML in
  field order, arrays as lists, strings/arrays longer than ``truncate_length`` cut with
  ``'...'``, ``--no-arr``/``--no-str`` abbreviations, ``--flow-style``).
* :func:`message_to_csv`: ``ros2 topic echo --csv`` (all leaves, comma separated).
* :func:`hz_text`: the two lines ``ros2 topic hz`` prints each second.
* :func:`parameter_text`: ``ros2 param get`` (``Double value is: 1.5`` ...).
"""

from __future__ import annotations

import array
import sys
from typing import Any

import yaml

try:  # numpy is a pinned dependency; keep the module importable without it anyway
    import numpy
    _NUMPY_ARRAY: tuple[type, ...] = (numpy.ndarray,)
    _NUMPY_NUMBER: tuple[type, ...] = (numpy.number, numpy.bool_)
except ImportError:  # pragma: no cover
    _NUMPY_ARRAY = ()
    _NUMPY_NUMBER = ()

#: ``ros2 topic echo`` truncates longer strings and arrays unless ``--full-length``.
DEFAULT_TRUNCATE_LENGTH = 128

_ARRAYS = (list, tuple, array.array, *_NUMPY_ARRAY)


def is_message(value: Any) -> bool:
    """Whether ``value`` is a generated ROS message instance."""
    return hasattr(value, 'get_fields_and_field_types') and hasattr(value, 'SLOT_TYPES')


def _element_type_name(slot: Any) -> str:
    kind = type(slot).__name__
    if kind == 'BasicType':
        return slot.typename
    if kind in ('UnboundedString', 'BoundedString'):
        return 'string'
    if kind in ('UnboundedWString', 'BoundedWString'):
        return 'wstring'
    if kind == 'NamespacedType':
        return '/'.join([*slot.namespaces, slot.name])
    if kind == 'NamedType':
        return slot.name
    return 'unknown'


def abbreviate_array(value: Any, slot: Any) -> str:
    """The ``--no-arr`` text of an array or sequence field."""
    kind = type(slot).__name__
    name = _element_type_name(getattr(slot, 'value_type', None))
    if kind == 'Array':
        return f'<array type: {name}[{slot.size}]>'
    if kind == 'BoundedSequence':
        return f'<sequence type: {name}[{slot.maximum_size}], length: {len(value)}>'
    if kind == 'UnboundedSequence':
        return f'<sequence type: {name}, length: {len(value)}>'
    return 'unknown'


def to_plain(value: Any, slot: Any = None, *, truncate_length: int | None = None,
             no_arr: bool = False, no_str: bool = False) -> Any:
    """A message (or field value) as plain dicts/lists/scalars, in field order."""
    if isinstance(value, bytes):
        if truncate_length is not None and len(value) > truncate_length:
            return ''.join(chr(c) for c in value[:truncate_length]) + '...'
        return ''.join(chr(c) for c in value)
    if isinstance(value, str):
        if no_str:
            return f'<string length: <{len(value)}>>'
        if truncate_length is not None and len(value) > truncate_length:
            return value[:truncate_length] + '...'
        return value
    if isinstance(value, _ARRAYS):
        if no_arr and slot is not None:
            return abbreviate_array(value, slot)
        items = list(value)
        cut = truncate_length is not None and len(items) > truncate_length
        if cut:
            items = items[:truncate_length]
        out = [to_plain(v, truncate_length=truncate_length, no_arr=no_arr, no_str=no_str)
               for v in items]
        if cut:
            out.append('...')
        return tuple(out) if isinstance(value, tuple) else out
    if isinstance(value, dict):
        return {to_plain(k): to_plain(v, truncate_length=truncate_length, no_arr=no_arr,
                                      no_str=no_str) for k, v in value.items()}
    if _NUMPY_NUMBER and isinstance(value, _NUMPY_NUMBER):
        return value.item()
    if isinstance(value, (bool, int, float)) or value is None:
        return value
    if is_message(value):
        fields = value.get_fields_and_field_types()
        return {name: to_plain(getattr(value, name), field_slot,
                               truncate_length=truncate_length, no_arr=no_arr, no_str=no_str)
                for name, field_slot in zip(fields, value.SLOT_TYPES, strict=True)}
    return value


def message_to_yaml(msg: Any, *, truncate_length: int | None = None, no_arr: bool = False,
                    no_str: bool = False, flow_style: bool = False) -> str:
    """The YAML ``ros2 topic echo`` prints for one message (ends with a newline)."""
    plain = to_plain(msg, truncate_length=truncate_length, no_arr=no_arr, no_str=no_str)
    return yaml.dump(plain, allow_unicode=True, width=sys.maxsize,
                     default_flow_style=flow_style, sort_keys=False)


def message_to_csv(msg: Any, *, truncate_length: int | None = None, no_arr: bool = False,
                   no_str: bool = False) -> str:
    """Every leaf of the message, comma separated (``ros2 topic echo --csv``)."""
    fields = msg.get_fields_and_field_types()
    return ','.join(_csv_value(getattr(msg, name), slot, truncate_length, no_arr, no_str)
                    for name, slot in zip(fields, msg.SLOT_TYPES, strict=True))


def _csv_value(value: Any, slot: Any, truncate_length: int | None, no_arr: bool,
               no_str: bool) -> str:
    if isinstance(value, _ARRAYS):
        if no_arr and slot is not None:
            return abbreviate_array(value, slot)
        parts: list[str] = []
        for index, item in enumerate(value):
            if truncate_length is not None and index >= truncate_length:
                parts.append('...')
                break
            parts.append(_csv_value(item, None, truncate_length, no_arr, no_str))
        return ','.join(parts)
    if isinstance(value, str):
        if no_str:
            return f'<string length: <{len(value)}>>'
        if truncate_length is not None and len(value) > truncate_length:
            return value[:truncate_length] + '...'
        return value
    if isinstance(value, bytes):
        if truncate_length is not None and len(value) > truncate_length:
            value = value[:truncate_length] + b'...'
        return str(value)
    if is_message(value):
        return message_to_csv(value, truncate_length=truncate_length, no_arr=no_arr,
                              no_str=no_str)
    return str(value)


def field_value(msg: Any, field_path: list[str]) -> Any:
    """Follow ``--field a.b`` into a message.

    Raises:
        AttributeError: a name on the path is not a field.
    """
    value = msg
    for name in field_path:
        if not is_message(value) or name not in value.get_fields_and_field_types():
            raise AttributeError(f"'{'.'.join(field_path)}': no field '{name}' in "
                                 f'{type(value).__name__}')
        value = getattr(value, name)
    return value


def hz_text(rate: float, min_delta: float, max_delta: float, std_dev: float,
            window: int) -> str:
    """The report ``ros2 topic hz`` prints (two lines, no trailing newline); times in s."""
    return (f'average rate: {rate:.3f}\n\tmin: {min_delta:.3f}s max: {max_delta:.3f}s '
            f'std dev: {std_dev:.5f}s window: {window}')


#: rcl_interfaces/msg/ParameterType codes -> (``ros2 param get`` label, ParameterValue field).
PARAMETER_TYPES: dict[int, tuple[str, str]] = {
    1: ('Boolean value is:', 'bool_value'),
    2: ('Integer value is:', 'integer_value'),
    3: ('Double value is:', 'double_value'),
    4: ('String value is:', 'string_value'),
    5: ('Byte values are:', 'byte_array_value'),
    6: ('Boolean values are:', 'bool_array_value'),
    7: ('Integer values are:', 'integer_array_value'),
    8: ('Double values are:', 'double_array_value'),
    9: ('String values are:', 'string_array_value'),
}
PARAMETER_TYPE_NAMES = {
    0: 'not set', 1: 'boolean', 2: 'integer', 3: 'double', 4: 'string', 5: 'byte array',
    6: 'boolean array', 7: 'integer array', 8: 'double array', 9: 'string array',
}


def parameter_text(parameter_value: Any, hide_type: bool = False) -> str:
    """What ``ros2 param get`` prints for an rcl_interfaces/msg/ParameterValue.

    Raises:
        ValueError: an unknown type code.
    """
    code = parameter_value.type
    if code == 0:
        return 'None' if hide_type else 'Parameter not set.'
    if code not in PARAMETER_TYPES:
        raise ValueError(f"Unknown parameter type '{code}'")
    label, field = PARAMETER_TYPES[code]
    value = getattr(parameter_value, field)
    return str(value) if hide_type else f'{label} {value}'
