"""Resolve ``pkg/msg/Type`` (or ``pkg/Type``) strings to installed interface classes."""

from __future__ import annotations

import importlib
from typing import Any

from vaa_ros2cli.common import CliError, split_type


def interface_class(type_name: str, default_kind: str = 'msg') -> Any:
    """The generated class of ``pkg/msg/Type``, ``pkg/srv/Type`` or ``pkg/action/Type``.

    Raises:
        CliError: invalid name, package not installed, or no such type in it.
    """
    package, kind, name = split_type(type_name, default_kind)
    try:
        module = importlib.import_module(f'{package}.{kind}')
    except ImportError as exc:
        raise CliError(f"The passed type '{type_name}' is invalid: cannot import "
                       f"'{package}.{kind}' ({exc})") from exc
    cls = getattr(module, name, None)
    if cls is None or not isinstance(cls, type):
        raise CliError(f"The passed type '{type_name}' is invalid: '{package}.{kind}' has no "
                       f"'{name}'")
    return cls


def message_class(type_name: str) -> Any:
    """The generated message class of ``pkg/msg/Type`` or ``pkg/Type`` (see interface_class).

    Raises:
        CliError: not an installed message type.
    """
    if split_type(type_name)[1] != 'msg':
        raise CliError(f"'{type_name}' is not a message type")
    return interface_class(type_name)


def resolver(type_name: str) -> Any:
    """A :data:`vaa_ros2cli.values.Resolver`: message class, ValueError if unknown."""
    try:
        return message_class(type_name)
    except CliError as exc:
        raise ValueError(str(exc)) from exc
