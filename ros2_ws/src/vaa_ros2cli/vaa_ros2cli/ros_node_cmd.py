"""``ros2 node list|info`` (ROS boundary of the ``ros2`` subset)."""

from __future__ import annotations

import argparse
import sys

from vaa_ros2cli.common import CliError, absolute_name, is_hidden
from vaa_ros2cli.ros_graph import CliNode


def list_nodes(args: argparse.Namespace) -> int:
    """``ros2 node list [-a] [-c]``: fully qualified names, sorted, hidden ones with ``-a``."""
    with CliNode(args) as cli:
        cli.spin_for(args.spin_time)
        names = cli.node_names(include_hidden=args.all)
    if args.count_nodes:
        print(len(names))
        return 0
    if len(set(names)) != len(names):
        print('WARNING: Be aware that there are nodes in the graph that share an exact name, '
              'which can have unintended side effects.', file=sys.stderr)
    for name in sorted(set(names)):
        print(name)
    return 0


def _print_section(title: str, names_and_types: list[tuple[str, list[str]]],
                   include_hidden: bool) -> None:
    print(f'  {title}:')
    lines = [f"    {name}: {', '.join(types)}" for name, types in sorted(names_and_types)
             if include_hidden or not is_hidden(name)]
    print(*lines, sep='\n')


def info(args: argparse.Namespace) -> int:
    """``ros2 node info NODE``: its subscribers, publishers, services and actions."""
    from rclpy.action.graph import (
        get_action_client_names_and_types_by_node,
        get_action_server_names_and_types_by_node,
    )

    wanted = absolute_name(args.node_name)
    with CliNode(args) as cli:
        found = cli.wait_for(lambda: wanted in cli.node_names(include_hidden=True),
                             args.spin_time)
        if not found:
            raise CliError(f"Unable to find node '{args.node_name}'")
        namespace, _, name = wanted.rpartition('/')
        namespace = namespace or '/'
        node = cli.node
        print(wanted)
        hidden = args.include_hidden
        _print_section('Subscribers',
                       node.get_subscriber_names_and_types_by_node(name, namespace), hidden)
        _print_section('Publishers',
                       node.get_publisher_names_and_types_by_node(name, namespace), hidden)
        _print_section('Service Servers',
                       node.get_service_names_and_types_by_node(name, namespace), hidden)
        _print_section('Service Clients',
                       node.get_client_names_and_types_by_node(name, namespace), hidden)
        _print_section('Action Servers',
                       get_action_server_names_and_types_by_node(node, name, namespace), hidden)
        _print_section('Action Clients',
                       get_action_client_names_and_types_by_node(node, name, namespace), hidden)
    return 0
