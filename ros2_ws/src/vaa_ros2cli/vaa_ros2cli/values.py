"""YAML values -> a ROS message, for ``ros2 topic pub`` (pure: no rclpy, no message import).

Only the generated class API is used: ``get_fields_and_field_types()``, ``SLOT_TYPES``
(rosidl_parser definition objects, read by class name and attributes) and ``setattr``.
Nested message instances come from the defaults the message already holds; elements of
message arrays/sequences need their class, which the caller's ``resolve`` callable
supplies from a ``pkg/msg/Type`` string.

Checked before anything is set, each failure a one-line :class:`FieldError` naming the
field path (``position.x``, ``points[2].z``): unknown field, wrong type (a string for a
number, a float for an integer, a number for a boolean or string...), integer and
float32 ranges, string bounds, fixed array sizes and sequence bounds. YAML 1.1 reads
``1e-3`` as a string, so float fields accept a string that parses as a float (as
ros2cli does). ``header: auto`` (a ``std_msgs/Header``) and ``stamp: now`` (a
``builtin_interfaces/Time``) are returned as paths the publisher refreshes with the
current time before each message.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Mapping
from typing import Any

import yaml

#: Step of a field path: an attribute name or an index into an array/sequence.
Step = str | int
#: Path from the message to a ``builtin_interfaces/Time`` to refresh before each publish.
StampPath = tuple[Step, ...]
#: Returns the message class for a ``pkg/msg/Type`` string.
Resolver = Callable[[str], type]

INTEGER_RANGES: dict[str, tuple[int, int]] = {
    'int8': (-2**7, 2**7 - 1), 'uint8': (0, 2**8 - 1),
    'int16': (-2**15, 2**15 - 1), 'uint16': (0, 2**16 - 1),
    'int32': (-2**31, 2**31 - 1), 'uint32': (0, 2**32 - 1),
    'int64': (-2**63, 2**63 - 1), 'uint64': (0, 2**64 - 1),
    'char': (0, 2**8 - 1), 'wchar': (0, 2**16 - 1),
}
FLOAT_TYPES = frozenset({'float', 'double', 'long double'})
#: Largest finite float32 (the generated setters refuse larger finite values).
FLOAT32_MAX = 3.4028234663852886e38
HEADER_TYPE = 'std_msgs/msg/Header'
TIME_TYPE = 'builtin_interfaces/msg/Time'


class ValuesError(ValueError):
    """The values text is not YAML, or not a mapping (the message is one line)."""


class FieldError(ValueError):
    """A value cannot go into a field; ``str()`` names the field path and the reason."""

    def __init__(self, path: str, reason: str) -> None:
        """Keep the dotted ``path`` and the ``reason`` apart for callers and tests."""
        super().__init__(f"Failed to populate field '{path}': {reason}")
        self.path = path
        self.reason = reason


def parse_values(text: str) -> dict[str, Any]:
    """Parse the ``values`` argument of ``ros2 topic pub`` (YAML, a mapping).

    Raises:
        ValuesError: invalid YAML or not a mapping.
    """
    try:
        data = yaml.safe_load(text)
    except yaml.YAMLError as exc:
        raise ValuesError('The passed value is not valid YAML: '
                          + ' '.join(str(exc).split())) from None
    if not isinstance(data, dict):
        raise ValuesError('The passed value needs to be a dictionary in YAML format')
    return data


def message_type_name(msg: Any) -> str:
    """``pkg/msg/Type`` of a generated message instance or class."""
    cls = msg if isinstance(msg, type) else type(msg)
    return f"{cls.__module__.split('.')[0]}/msg/{cls.__name__}"


def slot_type_name(slot: Any) -> str:
    """``pkg/msg/Type`` of a NamespacedType slot (other slot kinds: their class name)."""
    if type(slot).__name__ == 'NamespacedType':
        return '/'.join([*slot.namespaces, slot.name])
    return type(slot).__name__


def format_path(path: tuple[Step, ...]) -> str:
    """``('points', 2, 'x')`` -> ``points[2].x``."""
    text = ''
    for step in path:
        text += f'[{step}]' if isinstance(step, int) else (f'.{step}' if text else step)
    return text


def fill_message(msg: Any, values: Mapping[str, Any],
                 resolve: Resolver | None = None) -> list[StampPath]:
    """Set the fields of ``msg`` named in ``values`` (nested mappings for nested messages).

    Args:
        msg: a generated message instance, modified in place.
        values: field name -> value, as parsed from YAML.
        resolve: message class for a ``pkg/msg/Type`` (needed only to build the elements
            of message arrays/sequences).

    Returns:
        The paths of the Time fields to set to "now" before each publish.

    Raises:
        FieldError: the first value that does not fit, naming its field.
    """
    stamps: list[StampPath] = []
    _fill(msg, values, (), resolve, stamps)
    return stamps


def set_stamps(msg: Any, stamps: list[StampPath], sec: int, nanosec: int) -> None:
    """Write ``sec``/``nanosec`` into every Time field that :func:`fill_message` returned."""
    for path in stamps:
        target = msg
        for step in path:
            target = target[step] if isinstance(step, int) else getattr(target, step)
        target.sec = sec
        target.nanosec = nanosec


def _fill(msg: Any, values: Mapping[str, Any], path: tuple[Step, ...],
          resolve: Resolver | None, stamps: list[StampPath]) -> None:
    fields = msg.get_fields_and_field_types()
    slots = dict(zip(fields, msg.SLOT_TYPES, strict=True))
    for name, value in values.items():
        if not isinstance(name, str) or name not in fields:
            where = format_path((*path, str(name)))
            raise FieldError(where, f"{message_type_name(msg)} has no field '{name}' "
                                    f"(its fields: {', '.join(fields) or 'none'})")
        here = (*path, name)
        converted = _convert(value, slots[name], fields[name], here, getattr(msg, name),
                             resolve, stamps)
        try:
            setattr(msg, name, converted)
        except (AssertionError, TypeError, ValueError) as exc:
            raise FieldError(format_path(here), ' '.join(str(exc).split()) or
                             f'the value does not fit {fields[name]}') from exc


def _describe(value: Any) -> str:
    text = repr(value)
    if len(text) > 40:
        text = text[:37] + '...'
    return f'{text} ({type(value).__name__})'


def _convert(value: Any, slot: Any, type_text: str, path: tuple[Step, ...], current: Any,
             resolve: Resolver | None, stamps: list[StampPath]) -> Any:
    kind = type(slot).__name__
    if kind in ('Array', 'UnboundedSequence', 'BoundedSequence'):
        return _convert_array(value, slot, kind, type_text, path, resolve, stamps)
    if kind == 'NamespacedType':
        return _convert_message(value, slot, path, current, resolve, stamps)
    if kind in ('UnboundedString', 'BoundedString', 'UnboundedWString', 'BoundedWString'):
        return _convert_string(value, slot, kind, type_text, path)
    if kind == 'BasicType':
        return _convert_basic(value, slot.typename, type_text, path)
    raise FieldError(format_path(path), f'fields of type {type_text} are not supported')


def _convert_message(value: Any, slot: Any, path: tuple[Step, ...], current: Any,
                     resolve: Resolver | None, stamps: list[StampPath]) -> Any:
    type_name = slot_type_name(slot)
    if value == 'auto' and type_name == HEADER_TYPE:
        stamps.append((*path, 'stamp'))
        return current
    if value == 'now' and type_name == TIME_TYPE:
        stamps.append(path)
        return current
    if not isinstance(value, Mapping):
        hint = " or 'auto'" if type_name == HEADER_TYPE else (
            " or 'now'" if type_name == TIME_TYPE else '')
        raise FieldError(format_path(path), f'expects a mapping of the fields of {type_name}'
                                            f'{hint}, got {_describe(value)}')
    if current is None or not hasattr(current, 'get_fields_and_field_types'):
        current = _new_message(type_name, path, resolve)
    _fill(current, value, path, resolve, stamps)
    return current


def _new_message(type_name: str, path: tuple[Step, ...], resolve: Resolver | None) -> Any:
    if resolve is None:
        raise FieldError(format_path(path), f'cannot build a {type_name} (no type resolver)')
    try:
        return resolve(type_name)()
    except Exception as exc:  # noqa: BLE001 - any failure to load the type is the finding
        raise FieldError(format_path(path), f'cannot load {type_name}: {exc}') from exc


def _convert_array(value: Any, slot: Any, kind: str, type_text: str, path: tuple[Step, ...],
                   resolve: Resolver | None, stamps: list[StampPath]) -> list[Any]:
    element = slot.value_type
    element_kind = type(element).__name__
    is_octet = element_kind == 'BasicType' and element.typename == 'octet'
    if is_octet and isinstance(value, (bytes, bytearray)):
        value = list(value)
    if not isinstance(value, (list, tuple)):
        raise FieldError(format_path(path), f'expects a list ({type_text}), '
                                            f'got {_describe(value)}')
    if kind == 'Array' and len(value) != slot.size:
        raise FieldError(format_path(path), f'{type_text} needs exactly {slot.size} values, '
                                            f'got {len(value)}')
    if kind == 'BoundedSequence' and len(value) > slot.maximum_size:
        raise FieldError(format_path(path), f'{type_text} takes at most {slot.maximum_size} '
                                            f'values, got {len(value)}')
    element_text = type_text.split('[')[0] if kind == 'Array' else (
        type_text[len('sequence<'):].split(',')[0].rstrip('>'))
    out = []
    for index, item in enumerate(value):
        here = (*path, index)
        if element_kind == 'NamespacedType':
            out.append(_convert_message(item, element, here, None, resolve, stamps))
        else:
            out.append(_convert(item, element, element_text, here, None, resolve, stamps))
    return out


def _convert_string(value: Any, slot: Any, kind: str, type_text: str,
                    path: tuple[Step, ...]) -> str:
    if not isinstance(value, str):
        raise FieldError(format_path(path), f'expects a string ({type_text}), got '
                                            f'{_describe(value)}; quote it to send it as text')
    if kind.startswith('Bounded') and len(value) > slot.maximum_size:
        raise FieldError(format_path(path), f'{type_text} takes at most {slot.maximum_size} '
                                            f'characters, got {len(value)}')
    return value


def _convert_basic(value: Any, typename: str, type_text: str, path: tuple[Step, ...]) -> Any:
    where = format_path(path)
    if typename == 'boolean':
        if not isinstance(value, bool):
            raise FieldError(where, f'expects true or false ({type_text}), got '
                                    f'{_describe(value)}')
        return value
    if typename == 'octet':
        if isinstance(value, (bytes, bytearray)) and len(value) == 1:
            return bytes(value)
        if isinstance(value, int) and not isinstance(value, bool):
            if 0 <= value <= 255:
                return bytes([value])
            raise FieldError(where, f'value {value} is out of range for {type_text} [0, 255]')
        raise FieldError(where, f'expects an integer 0-255 ({type_text}), got '
                                f'{_describe(value)}')
    if typename in INTEGER_RANGES:
        if isinstance(value, bool) or not isinstance(value, int):
            raise FieldError(where, f'expects an integer ({type_text}), got {_describe(value)}')
        low, high = INTEGER_RANGES[typename]
        if not low <= value <= high:
            raise FieldError(where, f'value {value} is out of range for {type_text} '
                                    f'[{low}, {high}]')
        return value
    if typename in FLOAT_TYPES:
        return _convert_float(value, typename, type_text, where)
    raise FieldError(where, f'fields of type {type_text} are not supported')


def _convert_float(value: Any, typename: str, type_text: str, where: str) -> float:
    if isinstance(value, bool):
        raise FieldError(where, f'expects a number ({type_text}), got {_describe(value)}')
    if isinstance(value, int):
        try:
            number = float(value)
        except OverflowError:
            raise FieldError(where, f'value {value} is out of range for {type_text}') from None
    elif isinstance(value, float):
        number = value
    elif isinstance(value, str):
        try:
            number = float(value)
        except ValueError:
            raise FieldError(where, f'expects a number ({type_text}), got '
                                    f'{_describe(value)}') from None
    else:
        raise FieldError(where, f'expects a number ({type_text}), got {_describe(value)}')
    if typename == 'float' and math.isfinite(number) and abs(number) > FLOAT32_MAX:
        raise FieldError(where, f'value {number!r} is out of range for {type_text} '
                                f'(|x| <= {FLOAT32_MAX:.7g})')
    return number
