"""Names, type strings and the error type shared by the ``ros2`` verbs (pure)."""

from __future__ import annotations

#: Kinds of interface a type string may name.
INTERFACE_KINDS = ('msg', 'srv', 'action')


class CliError(Exception):
    """A user-facing failure: ``str(error)`` is the one line printed on stderr (exit 1)."""


def split_type(text: str, default_kind: str = 'msg') -> tuple[str, str, str]:
    """Split ``pkg/msg/Type`` (or ``pkg/Type``) into ``(pkg, kind, Type)``.

    Raises:
        CliError: the text is not of either form.
    """
    parts = text.strip().split('/')
    if len(parts) == 2:
        parts = [parts[0], default_kind, parts[1]]
    if len(parts) != 3 or not all(parts) or parts[1] not in INTERFACE_KINDS:
        raise CliError(f"Invalid type '{text}': expected 'package/{default_kind}/Name' "
                       f"or 'package/Name'")
    return parts[0], parts[1], parts[2]


def full_type_name(text: str, default_kind: str = 'msg') -> str:
    """``pkg/Type`` -> ``pkg/msg/Type``; a full name is returned unchanged."""
    return '/'.join(split_type(text, default_kind))


def absolute_name(name: str) -> str:
    """A name relative to the root namespace made absolute (``chatter`` -> ``/chatter``)."""
    name = name.strip()
    return name if name.startswith('/') else '/' + name


def is_hidden(name: str) -> bool:
    """Whether a topic or node name is hidden: one of its tokens starts with ``_``."""
    return any(token.startswith('_') for token in name.split('/') if token)


def join_name(namespace: str, name: str) -> str:
    """Fully qualified node name (``/uav`` and ``sim`` -> ``/uav/sim``)."""
    return namespace.rstrip('/') + '/' + name
