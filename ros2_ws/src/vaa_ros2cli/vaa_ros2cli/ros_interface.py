"""``ros2 interface proto TYPE``: a YAML prototype to start ``ros2 topic pub`` values from.

(``show``/``list``/``packages``/``package`` read files only: :mod:`.interfaces`.)
"""

from __future__ import annotations

import argparse

from vaa_ros2cli.common import CliError, split_type
from vaa_ros2cli.formatting import message_to_yaml
from vaa_ros2cli.ros_types import interface_class


def proto(args: argparse.Namespace) -> int:
    """Print the default message (a service's request, an action's goal) as quoted YAML."""
    _, kind, _ = split_type(args.type)
    cls = interface_class(args.type)
    if kind == 'srv':
        cls = cls.Request
    elif kind == 'action':
        cls = cls.Goal
    if not hasattr(cls, 'get_fields_and_field_types'):
        raise CliError(f"The passed type '{args.type}' is not a message")
    text = message_to_yaml(cls())
    print(text if args.no_quotes else f'"{text}"')
    return 0
