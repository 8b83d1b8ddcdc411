r"""Message definitions and type hashes of installed ROS 2 message types.

rosbag2's MCAP storage embeds, per type, a ``ros2msg`` schema: the type's
``.msg`` text verbatim, then every message type it depends on (sorted by
name, depth first, each once), each preceded by ``"\n" + "=" * 80 +
"\nMSG: pkg/Type\n"``. Channels carry the type's RIHS01 hash, which the
generator wrote to ``<Type>.json`` beside the ``.msg``. Both files are found
through the ament index (``<share>/<pkg>/msg/``); nothing here imports rclpy.
"""

from __future__ import annotations

import functools
import json
import re
from pathlib import Path

from ament_index_python.packages import PackageNotFoundError, get_package_share_directory

from vaa_bag.errors import BagError

#: Field types of ``.msg`` files that are not messages.
PRIMITIVE_TYPES = frozenset({
    'bool', 'byte', 'char', 'float32', 'float64', 'int8', 'uint8', 'int16', 'uint16',
    'int32', 'uint32', 'int64', 'uint64', 'string', 'wstring',
})

_SEPARATOR = '\n' + '=' * 80 + '\n'
_TYPE_NAME = re.compile(r'^([a-z][a-z0-9_]*)/(?:msg/)?([A-Z][A-Za-z0-9]*)$')
_FIELD_TYPE = re.compile(r'^(?:([a-z][a-z0-9_]*)/)?([A-Za-z][A-Za-z0-9_]*)')
_HASH = re.compile(r'^RIHS01_[0-9a-f]{64}$')


def split_type_name(type_name: str) -> tuple[str, str]:
    """Split ``pkg/msg/Type`` (or ``pkg/Type``) into package and type.

    Args:
        type_name: A message type name, e.g. ``sensor_msgs/msg/Imu``.

    Returns:
        ``(package, type)``, e.g. ``('sensor_msgs', 'Imu')``.

    Raises:
        BagError: If the name is not a message type name.
    """
    match = _TYPE_NAME.match(type_name) if isinstance(type_name, str) else None
    if match is None:
        raise BagError(f'{type_name!r} is not a message type name like pkg/msg/Type')
    return match.group(1), match.group(2)


def canonical_type_name(type_name: str) -> str:
    """Return the ``pkg/msg/Type`` form of a message type name.

    Args:
        type_name: ``pkg/msg/Type`` or ``pkg/Type``.

    Returns:
        ``pkg/msg/Type``.

    Raises:
        BagError: If the name is not a message type name.
    """
    package, name = split_type_name(type_name)
    return f'{package}/msg/{name}'


def _interface_file(type_name: str, suffix: str) -> Path:
    """Locate ``<share>/<pkg>/msg/<Type><suffix>`` through the ament index."""
    package, name = split_type_name(type_name)
    try:
        share = get_package_share_directory(package)
    except (PackageNotFoundError, ValueError):
        raise BagError(
            f'unknown message type {type_name!r}: package {package!r} is not in the ament index'
        ) from None
    path = Path(share) / 'msg' / f'{name}{suffix}'
    if not path.is_file():
        raise BagError(f'unknown message type {type_name!r}: {path} does not exist')
    return path


def _read_msg_text(type_name: str) -> str:
    """Return the ``.msg`` file of a type verbatim (no newline translation)."""
    path = _interface_file(type_name, '.msg')
    try:
        return path.read_bytes().decode('utf-8')
    except (OSError, UnicodeDecodeError) as exc:
        raise BagError(f'cannot read {path}: {exc}') from None


def msg_dependencies(package: str, text: str) -> set[str]:
    """Return the message types that the fields of one ``.msg`` text use directly.

    Args:
        package: The package the text belongs to (resolves unqualified names).
        text: The ``.msg`` text.

    Returns:
        Canonical ``pkg/msg/Type`` names; primitives and constants are left out.
    """
    found: set[str] = set()
    for line in text.splitlines():
        line = line.split('#', 1)[0].strip()
        match = _FIELD_TYPE.match(line)
        if not line or match is None:
            continue
        field_package, name = match.groups()
        if field_package is None and name in PRIMITIVE_TYPES:
            continue
        found.add(f'{field_package or package}/msg/{name}')
    return found


@functools.lru_cache(maxsize=256)
def message_definition(type_name: str) -> str:
    r"""Return the complete ``ros2msg`` definition of a type, as rosbag2 embeds it.

    Args:
        type_name: ``pkg/msg/Type`` (or ``pkg/Type``), e.g. ``vaa_msgs/msg/EstimatorState``.

    Returns:
        The type's ``.msg`` text verbatim, then each dependency (sorted, depth
        first, each once) as ``"\n" + "=" * 80 + "\nMSG: pkg/Type\n" + text``.

    Raises:
        BagError: If the type or one of its dependencies is not installed.
    """
    root = canonical_type_name(type_name)
    seen = {root}

    def expand(name: str) -> str:
        package, _ = split_type_name(name)
        text = _read_msg_text(name)
        parts = [text]
        for dep in sorted(msg_dependencies(package, text)):
            if dep in seen:
                continue
            seen.add(dep)
            dep_package, dep_name = split_type_name(dep)
            parts.append(f'{_SEPARATOR}MSG: {dep_package}/{dep_name}\n')
            parts.append(expand(dep))
        return ''.join(parts)

    return expand(root)


@functools.lru_cache(maxsize=256)
def type_hash(type_name: str) -> str:
    """Return the RIHS01 type description hash of an installed message type.

    Args:
        type_name: ``pkg/msg/Type`` (or ``pkg/Type``), e.g. ``sensor_msgs/msg/Imu``.

    Returns:
        ``'RIHS01_'`` followed by 64 lower-case hex digits, read from the
        ``type_hashes`` list of ``<share>/<pkg>/msg/<Type>.json``.

    Raises:
        BagError: If the type is not installed or its ``.json`` has no valid hash for it.
    """
    canonical = canonical_type_name(type_name)
    path = _interface_file(canonical, '.json')
    try:
        hashes = json.loads(path.read_text(encoding='utf-8'))['type_hashes']
        value = next(h['hash_string'] for h in hashes if h['type_name'] == canonical)
    except (OSError, ValueError, KeyError, TypeError, StopIteration):
        raise BagError(f'{path} holds no type hash for {canonical}') from None
    if not isinstance(value, str) or not _HASH.match(value):
        raise BagError(f'{path} holds a malformed type hash for {canonical}: {value!r}')
    return value
