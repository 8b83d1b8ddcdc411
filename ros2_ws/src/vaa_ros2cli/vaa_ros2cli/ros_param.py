"""``ros2 param list|get|set`` through the nodes' parameter services (ROS boundary)."""

from __future__ import annotations

import argparse
import sys
from typing import Any

from rcl_interfaces.msg import Parameter, ParameterType, ParameterValue
from rcl_interfaces.srv import DescribeParameters, GetParameters, ListParameters, SetParameters

from vaa_ros2cli.common import CliError, absolute_name
from vaa_ros2cli.formatting import PARAMETER_TYPE_NAMES, parameter_text
from vaa_ros2cli.ros_graph import CliNode

#: Longest wait for a parameter service to appear and to answer.
SERVICE_TIMEOUT = 5.0


def _call(cli: CliNode, service_type: Any, service: str, request: Any) -> Any:
    client = cli.node.create_client(service_type, service)
    try:
        if not client.wait_for_service(timeout_sec=SERVICE_TIMEOUT):
            raise CliError(f"Wait for service timed out: '{service}'")
        future = client.call_async(request)
        cli.executor.spin_until_future_complete(future, timeout_sec=SERVICE_TIMEOUT)
        if not future.done():
            raise CliError(f"No answer from '{service}' within {SERVICE_TIMEOUT:g} s")
        if future.exception() is not None:
            raise CliError(f"Exception while calling service '{service}': "
                           f'{future.exception()}')
        return future.result()
    finally:
        cli.node.destroy_client(client)


def _find_node(cli: CliNode, args: argparse.Namespace) -> str:
    wanted = absolute_name(args.node_name)
    if not cli.wait_for(lambda: wanted in cli.node_names(args.include_hidden_nodes),
                        args.spin_time):
        raise CliError('Node not found')
    return wanted


def list_parameters(args: argparse.Namespace) -> int:
    """``ros2 param list [NODE]``: names (two-space indented) per node, sorted."""
    with CliNode(args) as cli:
        if args.node_name:
            nodes = [_find_node(cli, args)]
        else:
            cli.spin_for(args.spin_time)
            services = {name for name, _ in cli.node.get_service_names_and_types()}
            nodes = [n for n in sorted(set(cli.node_names(args.include_hidden_nodes)))
                     if f'{n}/list_parameters' in services]
        for node_name in nodes:
            request = ListParameters.Request(prefixes=list(args.param_prefixes))
            try:
                response = _call(cli, ListParameters, f'{node_name}/list_parameters', request)
            except CliError as exc:
                if args.node_name:
                    raise
                print(f"Exception while calling service of node '{node_name}': {exc}",
                      file=sys.stderr)
                continue
            names = sorted(response.result.names)
            if not args.node_name:
                print(f'{node_name}:')
            types: dict[str, str] = {}
            if args.param_type and names:
                described = _call(cli, DescribeParameters, f'{node_name}/describe_parameters',
                                  DescribeParameters.Request(names=names))
                types = {d.name: PARAMETER_TYPE_NAMES.get(d.type, str(d.type))
                         for d in described.descriptors}
            for name in names:
                print(f'  {name} (type: {types.get(name, "?")})' if args.param_type
                      else f'  {name}')
    return 0


def get(args: argparse.Namespace) -> int:
    """``ros2 param get NODE NAME``: ``Double value is: 1.5`` and the like."""
    with CliNode(args) as cli:
        node_name = _find_node(cli, args)
        response = _call(cli, GetParameters, f'{node_name}/get_parameters',
                         GetParameters.Request(names=[args.parameter_name]))
    if not response.values:
        raise CliError('Parameter not set')
    value = response.values[0]
    try:
        text = parameter_text(value, hide_type=args.hide_type)
    except ValueError as exc:
        raise CliError(str(exc)) from None
    print(text)
    return 0 if value.type != ParameterType.PARAMETER_NOT_SET else 1


def parameter_value(text: str) -> ParameterValue:
    """The typed value ``ros2 param set`` sends for ``text`` (YAML decides the type)."""
    from rclpy.parameter import get_parameter_value

    try:
        return get_parameter_value(text)
    except (AssertionError, TypeError, ValueError):
        return ParameterValue(type=ParameterType.PARAMETER_STRING, string_value=text)


def set_(args: argparse.Namespace) -> int:
    """``ros2 param set NODE NAME VALUE``: ``Set parameter successful`` or the node's reason."""
    parameter = Parameter(name=args.parameter_name, value=parameter_value(args.value))
    with CliNode(args) as cli:
        node_name = _find_node(cli, args)
        response = _call(cli, SetParameters, f'{node_name}/set_parameters',
                         SetParameters.Request(parameters=[parameter]))
    result = response.results[0]
    if result.successful:
        print('Set parameter successful' + (f': {result.reason}' if result.reason else ''))
        return 0
    raise CliError('Setting parameter failed' + (f': {result.reason}' if result.reason else ''))
