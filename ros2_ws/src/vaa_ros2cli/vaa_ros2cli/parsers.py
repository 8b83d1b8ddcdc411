"""The grammar of the ``ros2`` subset: argparse parsers, no ROS import (fast ``--help``).

Names, defaults and help follow Jazzy's ros2cli. Each verb's parser sets
``handler='module:function'``; ``__main__`` imports that module only when the verb runs.
Options that only make sense with the ros2 daemon (``--no-daemon``) are accepted and
ignored; ``--spin-time`` is how long to wait for DDS discovery, since there is no daemon
keeping a graph cache.
"""

from __future__ import annotations

import argparse

QOS_PROFILES = ('unknown', 'default', 'system_default', 'sensor_data', 'services_default',
                'parameters', 'parameter_events', 'action_status_default', 'best_available')
QOS_HISTORY = ('system_default', 'keep_last', 'keep_all', 'unknown')
QOS_RELIABILITY = ('system_default', 'reliable', 'best_effort', 'unknown', 'best_available')
QOS_DURABILITY = ('system_default', 'transient_local', 'volatile', 'unknown', 'best_available')
QOS_LIVELINESS = ('system_default', 'automatic', 'manual_by_topic', 'unknown',
                  'best_available')

#: Seconds that listing verbs spend collecting the graph (no daemon holds it for us).
LIST_SPIN_TIME = 2.0
#: Longest wait for a named topic or node to be discovered (returns as soon as it is).
LOOKUP_TIMEOUT = 5.0

COMMANDS = {
    'bag': 'Various rosbag related sub-commands',
    'interface': 'Show information about ROS interfaces',
    'node': 'Various node related sub-commands',
    'param': 'Various param related sub-commands',
    'topic': 'Various topic related sub-commands',
}


def positive_float(text: str) -> float:
    """Argparse type: a float > 0."""
    value = float(text)
    if not value > 0.0:
        raise argparse.ArgumentTypeError('value must be positive')
    return value


def nonnegative_float(text: str) -> float:
    """Argparse type: a float >= 0."""
    value = float(text)
    if not value >= 0.0:
        raise argparse.ArgumentTypeError('value must be non-negative')
    return value


def positive_int(text: str) -> int:
    """Argparse type: an integer > 0."""
    try:
        value = int(text)
    except ValueError:
        value = -1
    if value <= 0:
        raise argparse.ArgumentTypeError('value must be a positive integer')
    return value


def nonnegative_int(text: str) -> int:
    """Argparse type: an integer >= 0."""
    try:
        value = int(text)
    except ValueError:
        value = -1
    if value < 0:
        raise argparse.ArgumentTypeError('value must be a non-negative integer')
    return value


def add_node_arguments(parser: argparse.ArgumentParser, spin_default: float) -> None:
    """Options of every verb that creates a ROS node."""
    parser.add_argument(
        '--spin-time', type=nonnegative_float, default=spin_default, metavar='S',
        help='Seconds to wait for discovery: listing verbs collect the graph that long, '
             'lookups of a named topic or node wait at most that long '
             f'(default: {spin_default:g}; there is no daemon caching the graph)')
    parser.add_argument('--no-daemon', action='store_true',
                        help='Accepted for compatibility; this ros2 never uses a daemon')
    parser.add_argument('--use-sim-time', action='store_true',
                        help='Enable ROS simulation time (the node follows /clock)')


def add_qos_arguments(parser: argparse.ArgumentParser, verb: str, default_profile: str) -> None:
    """The ``--qos-*`` options of ``echo``/``pub``/``hz`` (names as ros2cli)."""
    adapt = verb != 'publish'
    parser.add_argument(
        '--qos-profile', choices=QOS_PROFILES, default=default_profile,
        help=f'Quality of service preset profile to {verb} with (default: {default_profile})')
    parser.add_argument(
        '--qos-depth', metavar='N', type=nonnegative_int, default=None,
        help=f'Queue size setting to {verb} with (overrides depth value of --qos-profile '
             'option)')
    parser.add_argument(
        '--qos-history', choices=QOS_HISTORY, default=None,
        help=f'History of samples setting to {verb} with (overrides history value of '
             '--qos-profile option)')
    parser.add_argument(
        '--qos-reliability', choices=QOS_RELIABILITY, default=None,
        help=f'Quality of service reliability setting to {verb} with (overrides reliability '
             'value of --qos-profile option' +
             (', default: automatically match existing publishers)' if adapt else ')'))
    parser.add_argument(
        '--qos-durability', choices=QOS_DURABILITY, default=None,
        help=f'Quality of service durability setting to {verb} with (overrides durability '
             'value of --qos-profile option' +
             (', default: automatically match existing publishers)' if adapt else ')'))
    parser.add_argument(
        '--qos-liveliness', choices=QOS_LIVELINESS, default=None,
        help=f'Quality of service liveliness setting to {verb} with (overrides liveliness '
             'value of --qos-profile option)')
    parser.add_argument(
        '--qos-liveliness-lease-duration-seconds', type=nonnegative_float, default=None,
        metavar='S', help=f'Quality of service liveliness lease duration to {verb} with '
                          '(overrides liveliness_lease_duration value of --qos-profile option)')


def _verb(sub: argparse._SubParsersAction, name: str, summary: str, handler: str,
          description: str | None = None) -> argparse.ArgumentParser:
    parser = sub.add_parser(name, help=summary, description=description or summary,
                            formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.set_defaults(handler=handler)
    return parser


def _subcommands(parser: argparse.ArgumentParser, dest: str,
                 prefix: str) -> argparse._SubParsersAction:
    """Subcommands listed as ros2cli lists them (a ``Commands:`` table after the options)."""
    parser.formatter_class = argparse.RawDescriptionHelpFormatter
    return parser.add_subparsers(
        dest=dest, help=argparse.SUPPRESS,
        metavar=f'Call `{prefix} <command> -h` for more detailed usage.')


def _list_subcommands(parser: argparse.ArgumentParser, sub: argparse._SubParsersAction,
                      prefix: str) -> None:
    rows = sorted((action.dest, action.help or '') for action in sub._choices_actions)
    width = max(len(name) for name, _ in rows)
    parser.epilog = ('Commands:\n' + '\n'.join(f'  {n:<{width}}  {h}' for n, h in rows)
                     + f'\n\n  Call `{prefix} <command> -h` for more detailed usage.')


def _command(sub: argparse._SubParsersAction, name: str) -> argparse._SubParsersAction:
    parser = sub.add_parser(name, help=COMMANDS[name], description=COMMANDS[name])
    parser.set_defaults(command_parser=parser)
    return _subcommands(parser, 'verb', f'ros2 {name}')


def _add_topic(sub: argparse._SubParsersAction) -> None:
    verbs = _command(sub, 'topic')
    _topic_list(verbs)
    _topic_info(verbs)
    _topic_type(verbs)
    _topic_find(verbs)
    _topic_echo(verbs)
    _topic_pub(verbs)
    _topic_hz(verbs)


def _topic_list(verbs: argparse._SubParsersAction) -> None:
    """``ros2 topic list``: its options, as in Jazzy's ros2cli."""
    p = _verb(verbs, 'list', 'Output a list of available topics', 'ros_topic:list_topics')
    p.add_argument('-t', '--show-types', action='store_true',
                   help='Additionally show the topic type')
    p.add_argument('-c', '--count-topics', action='store_true',
                   help='Only display the number of topics discovered')
    p.add_argument('--include-hidden-topics', action='store_true',
                   help='Consider hidden topics as well')
    p.add_argument('-v', '--verbose', action='store_true',
                   help='List full details about each topic')
    add_node_arguments(p, LIST_SPIN_TIME)


def _topic_info(verbs: argparse._SubParsersAction) -> None:
    """``ros2 topic info TOPIC``: its options, as in Jazzy's ros2cli."""
    p = _verb(verbs, 'info', 'Print information about a topic', 'ros_topic:info')
    p.add_argument('topic_name', help="Name of the ROS topic to get info (e.g. '/chatter')")
    p.add_argument('-v', '--verbose', action='store_true',
                   help='Prints detailed information like the node name, node namespace, '
                        'topic type, topic type hash, GUID, and QoS Profile of the publishers '
                        'and subscribers to this topic')
    add_node_arguments(p, LOOKUP_TIMEOUT)


def _topic_type(verbs: argparse._SubParsersAction) -> None:
    """``ros2 topic type TOPIC``: its options, as in Jazzy's ros2cli."""
    p = _verb(verbs, 'type', "Print a topic's type", 'ros_topic:topic_type')
    p.add_argument('topic_name', help="Name of the ROS topic to get type (e.g. '/chatter')")
    add_node_arguments(p, LOOKUP_TIMEOUT)


def _topic_find(verbs: argparse._SubParsersAction) -> None:
    """``ros2 topic find TYPE``: its options, as in Jazzy's ros2cli."""
    p = _verb(verbs, 'find', 'Output a list of available topics of a given type',
              'ros_topic:find')
    p.add_argument('topic_type', help="Name of the ROS topic type to filter for "
                                      "(e.g. 'std_msgs/msg/String')")
    p.add_argument('-c', '--count-topics', action='store_true',
                   help='Only display the number of topics discovered')
    p.add_argument('--include-hidden-topics', action='store_true',
                   help='Consider hidden topics as well')
    add_node_arguments(p, LIST_SPIN_TIME)


def _topic_echo(verbs: argparse._SubParsersAction) -> None:
    """``ros2 topic echo TOPIC [TYPE]``: its options, as in Jazzy's ros2cli."""
    p = _verb(verbs, 'echo', 'Output messages from a topic', 'ros_topic:echo')
    p.add_argument('topic_name', help="Name of the ROS topic to listen to (e.g. '/chatter')")
    p.add_argument('message_type', nargs='?',
                   help="Type of the ROS message (e.g. 'std_msgs/msg/String')")
    add_qos_arguments(p, 'subscribe', 'sensor_data')
    p.add_argument('--csv', action='store_true',
                   help='Output all recursive fields separated by commas (e.g. for plotting)')
    p.add_argument('--field', default=None,
                   help="Echo a selected field of a message. Use '.' to select sub-fields. "
                        'For example, to echo the position field of a nav_msgs/msg/Odometry '
                        "message: 'ros2 topic echo /odom --field pose.pose.position'")
    p.add_argument('-f', '--full-length', action='store_true',
                   help="Output all elements for arrays, bytes, and string with a length > "
                        "'--truncate-length', by default they are truncated after "
                        "'--truncate-length' elements with '...'")
    p.add_argument('-l', '--truncate-length', type=nonnegative_int, default=128,
                   help='The length to truncate arrays, bytes, and string to (default: 128)')
    p.add_argument('--no-arr', action='store_true', help="Don't print array fields of messages")
    p.add_argument('--no-str', action='store_true',
                   help="Don't print string fields of messages")
    p.add_argument('--flow-style', action='store_true',
                   help='Print collections in the flow style (not available with csv format)')
    p.add_argument('--no-lost-messages', action='store_true',
                   help="Don't report when a message is lost")
    p.add_argument('--lost-messages', action='store_true', help='DEPRECATED: Does nothing')
    p.add_argument('--raw', action='store_true', help='Echo the raw binary representation')
    p.add_argument('--filter', dest='filter_expr', default=None,
                   help='Python expression to filter messages that are printed. Expression '
                        'can use Python builtins as well as m (the message).')
    p.add_argument('--once', action='store_true',
                   help='Print the first message received and then exit.')
    p.add_argument('--timeout', metavar='N', type=positive_float, default=None,
                   help='Set a timeout in seconds for waiting; exit 1 if no message was '
                        'printed by then')
    p.add_argument('-i', '--include-message-info', action='store_true',
                   help='Shows the associated message info.')
    add_node_arguments(p, LOOKUP_TIMEOUT)


def _topic_pub(verbs: argparse._SubParsersAction) -> None:
    """``ros2 topic pub TOPIC TYPE [VALUES]``: its options, as in Jazzy's ros2cli."""
    p = _verb(verbs, 'pub', 'Publish a message to a topic', 'ros_topic:pub')
    p.add_argument('topic_name', help="Name of the ROS topic to publish to (e.g. '/chatter')")
    p.add_argument('message_type', help="Type of the ROS message (e.g. 'std_msgs/msg/String')")
    p.add_argument('values', nargs='?', default='{}',
                   help='Values to fill the message with in YAML format (e.g. '
                        '"data: Hello World"), otherwise the message will be published with '
                        "default values; 'header: auto' and 'stamp: now' fill stamps with the "
                        'current time')
    p.add_argument('-r', '--rate', metavar='N', type=positive_float, default=1.0,
                   help='Publishing rate in Hz (default: 1)')
    p.add_argument('-p', '--print', metavar='N', type=int, default=1,
                   help='Only print every N-th published message (default: 1)')
    group = p.add_mutually_exclusive_group()
    group.add_argument('-1', '--once', action='store_true', help='Publish one message and exit')
    group.add_argument('-t', '--times', type=nonnegative_int, default=0,
                       help='Publish this number of times and then exit')
    p.add_argument('-w', '--wait-matching-subscriptions', type=nonnegative_int, default=None,
                   help='Wait until finding the specified number of matching subscriptions. '
                        'Defaults to 1 when using "-1"/"--once"/"--times" (then at most '
                        '--max-wait-time-secs, default 5 s), otherwise defaults to 0.')
    p.add_argument('--max-wait-time-secs', type=positive_float, default=None, metavar='S',
                   help='Longest wait for matching subscriptions before publishing anyway '
                        '(default: 5 s for the implicit wait of -1/-t, none for an explicit '
                        '-w)')
    p.add_argument('--keep-alive', metavar='N', type=nonnegative_float, default=0.1,
                   help='Keep publishing node alive for N seconds after the last msg '
                        '(default: 0.1)')
    p.add_argument('-n', '--node-name', help='Name of the created publishing node')
    add_qos_arguments(p, 'publish', 'default')
    add_node_arguments(p, LOOKUP_TIMEOUT)


def _topic_hz(verbs: argparse._SubParsersAction) -> None:
    """``ros2 topic hz TOPIC``: its options, as in Jazzy's ros2cli."""
    p = _verb(verbs, 'hz', 'Print the average receiving rate to screen', 'ros_topic:hz',
              description='Print the average receiving rate to screen.\n\nnote:\n  This rate '
                          'reflects the receiving rate on subscription, which might be\n  '
                          'affected by platform resources and QoS configuration, and may not\n'
                          "  exactly match the publisher's rate.")
    p.add_argument('topic_name', help="Name of the ROS topic to listen to (e.g. '/chatter')")
    p.add_argument('-w', '--window', dest='window_size', type=positive_int, default=10000,
                   metavar='WINDOW',
                   help='window size, in # of messages, for calculating rate (default: 10000)')
    p.add_argument('--filter', dest='filter_expr', default=None, metavar='EXPR',
                   help='only measure messages matching the specified Python expression')
    p.add_argument('--wall-time', dest='use_wtime', action='store_true',
                   help='calculates rate using wall time which can be helpful when clock is '
                        'not published during simulation')
    add_node_arguments(p, LOOKUP_TIMEOUT)


def _add_interface(sub: argparse._SubParsersAction) -> None:
    verbs = _command(sub, 'interface')

    p = _verb(verbs, 'show', 'Output the interface definition', 'interfaces:show')
    comments = p.add_mutually_exclusive_group()
    comments.add_argument('--all-comments', action='store_true',
                          help='Show all comments, including for nested interface definitions')
    comments.add_argument('--no-comments', action='store_true',
                          help='Show no comments or whitespace')
    p.add_argument('type', help="Show an interface definition (e.g. "
                                "'example_interfaces/msg/String'). Passing '-' reads the "
                                "argument from stdin (e.g. 'ros2 topic type /chatter | "
                                "ros2 interface show -').")

    p = _verb(verbs, 'list', 'List all interface types available', 'interfaces:list_all')
    _add_only_flags(p)

    p = _verb(verbs, 'packages', 'Output a list of packages that provide interfaces',
              'interfaces:packages')
    _add_only_flags(p)

    p = _verb(verbs, 'package', 'Output a list of available interface types within one '
                                'package', 'interfaces:package')
    p.add_argument('package_name', help='Name of the ROS package (e.g. \'example_interfaces\')')

    p = _verb(verbs, 'proto', 'Output an interface prototype', 'ros_interface:proto')
    p.add_argument('type', help="Show an interface definition (e.g. 'std_msgs/msg/String')")
    p.add_argument('--no-quotes', action='store_true',
                   help='if true output has no outer quotes.')


def _add_only_flags(parser: argparse.ArgumentParser) -> None:
    parser.add_argument('-m', '--only-msgs', action='store_true',
                        help='Print out only the message types')
    parser.add_argument('-s', '--only-srvs', action='store_true',
                        help='Print out only the service types')
    parser.add_argument('-a', '--only-actions', action='store_true',
                        help='Print out only the action types')


def _add_node(sub: argparse._SubParsersAction) -> None:
    verbs = _command(sub, 'node')

    p = _verb(verbs, 'list', 'Output a list of available nodes', 'ros_node_cmd:list_nodes')
    p.add_argument('-a', '--all', action='store_true', help='Display all nodes even hidden ones')
    p.add_argument('-c', '--count-nodes', action='store_true',
                   help='Only display the number of nodes discovered')
    add_node_arguments(p, LIST_SPIN_TIME)

    p = _verb(verbs, 'info', 'Output information about a node', 'ros_node_cmd:info')
    p.add_argument('node_name', help='Node name to request information')
    p.add_argument('--include-hidden', action='store_true',
                   help='Display hidden topics, services, and actions as well')
    add_node_arguments(p, LOOKUP_TIMEOUT)


def _add_param(sub: argparse._SubParsersAction) -> None:
    verbs = _command(sub, 'param')

    p = _verb(verbs, 'list', 'Output a list of available parameters',
              'ros_param:list_parameters')
    p.add_argument('node_name', nargs='?', help='Name of the ROS node')
    p.add_argument('--include-hidden-nodes', action='store_true',
                   help='Consider hidden nodes as well')
    p.add_argument('--param-prefixes', nargs='+', default=[],
                   help='Only list parameters with the provided prefixes')
    p.add_argument('--param-type', action='store_true',
                   help='Print parameter types with parameter names')
    add_node_arguments(p, LIST_SPIN_TIME)

    p = _verb(verbs, 'get', 'Get parameter', 'ros_param:get')
    p.add_argument('node_name', help='Name of the ROS node')
    p.add_argument('parameter_name', help='Name of the parameter')
    p.add_argument('--include-hidden-nodes', action='store_true',
                   help='Consider hidden nodes as well')
    p.add_argument('--hide-type', action='store_true', help='Hide the type information')
    add_node_arguments(p, LOOKUP_TIMEOUT)

    p = _verb(verbs, 'set', 'Set parameter', 'ros_param:set_')
    p.add_argument('node_name', help='Name of the ROS node')
    p.add_argument('parameter_name', help='Name of the parameter')
    p.add_argument('value', help='Value of the parameter (YAML: 1 is an integer, 1.0 a double, '
                                 'true a boolean, [1, 2] an integer array, else a string)')
    p.add_argument('--include-hidden-nodes', action='store_true',
                   help='Consider hidden nodes as well')
    add_node_arguments(p, LOOKUP_TIMEOUT)


def build_parser() -> argparse.ArgumentParser:
    """The ``ros2`` parser with every command and verb of this subset."""
    parser = argparse.ArgumentParser(
        prog='ros2', description='ros2 is an extensible command-line tool for ROS 2.\n'
                                 "(the VAA project's subset for the pip environment: "
                                 'docs/ROS2_CLI.md)',
        formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument(
        '--use-python-default-buffering', action='store_true',
        help='Do not force line buffering in stdout and instead use the python default '
             'buffering')
    sub = _subcommands(parser, 'command', 'ros2')
    bag = sub.add_parser('bag', help=COMMANDS['bag'], add_help=False,
                         description=COMMANDS['bag'] + ' (vaa_ros2cli.bag)')
    bag.set_defaults(handler='bag')
    _add_interface(sub)
    _add_node(sub)
    _add_param(sub)
    _add_topic(sub)
    _list_all(parser, 'ros2')
    return parser


def _list_all(parser: argparse.ArgumentParser, prefix: str) -> None:
    for action in parser._actions:
        if isinstance(action, argparse._SubParsersAction):
            _list_subcommands(parser, action, prefix)
            for name, child in action.choices.items():
                _list_all(child, f'{prefix} {name}')
