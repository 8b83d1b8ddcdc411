"""``ros2 topic list|info|type|find|echo|pub|hz`` (ROS boundary of the ``ros2`` subset)."""

from __future__ import annotations

import argparse
import sys
import time
from collections.abc import Callable
from typing import Any

import yaml
from rclpy.clock import Clock, ClockType
from rclpy.duration import Duration
from rclpy.qos import QoSProfile, ReliabilityPolicy, qos_policy_name_from_kind

from vaa_ros2cli.common import CliError, full_type_name, is_hidden
from vaa_ros2cli.formatting import (
    field_value,
    hz_text,
    is_message,
    message_to_csv,
    message_to_yaml,
)
from vaa_ros2cli.rates import RateWindow
from vaa_ros2cli.ros_graph import (
    CliNode,
    adapt_to_publishers,
    qos_from_args,
    qos_overridden,
    topic_name,
)
from vaa_ros2cli.ros_types import message_class, resolver
from vaa_ros2cli.values import (
    FieldError,
    ValuesError,
    fill_message,
    parse_values,
    set_stamps,
)

#: What rmw reports as the node of an endpoint whose node is not discovered yet.
UNKNOWN_NODE_NAME = '_NODE_NAME_UNKNOWN_'
#: Longest implicit wait of ``pub -1``/``-t`` for a matching subscription, then publish anyway.
IMPLICIT_WAIT_TIME = 5.0


def _visible(names_and_types: list[tuple[str, list[str]]],
             include_hidden: bool) -> list[tuple[str, list[str]]]:
    return sorted((name, list(types)) for name, types in names_and_types
                  if include_hidden or not is_hidden(name))


def list_topics(args: argparse.Namespace) -> int:
    """``ros2 topic list [-t] [-c] [-v] [--include-hidden-topics]``."""
    with CliNode(args) as cli:
        cli.spin_for(args.spin_time)
        topics = _visible(cli.node.get_topic_names_and_types(), args.include_hidden_topics)
        if args.count_topics:
            print(len(topics))
            return 0
        if args.verbose:
            for title, count, noun in (
                    ('Published topics:', cli.node.count_publishers, 'publisher'),
                    ('Subscribed topics:', cli.node.count_subscribers, 'subscriber')):
                print(title)
                for name, types in topics:
                    n = count(name)
                    if n:
                        print(f" * {name} [{', '.join(types)}] {n} {noun}{'' if n == 1 else 's'}")
                print()
            return 0
        for name, types in topics:
            print(f"{name} [{', '.join(types)}]" if args.show_types else name)
    return 0


def info(args: argparse.Namespace) -> int:
    """``ros2 topic info TOPIC [-v]``: type, publisher and subscription counts."""
    topic = topic_name(args.topic_name)
    with CliNode(args) as cli:
        types = cli.wait_for(lambda: cli.topic_types(topic), args.spin_time)
        if not types:
            raise CliError(f"Unknown topic '{topic}'")
        if args.verbose:  # endpoints can be discovered before the names of their nodes
            cli.wait_for(lambda: _endpoint_nodes_known(cli, topic), args.spin_time, settle=0)
        end = '\n\n' if args.verbose else '\n'
        print(f'Type: {types[0] if len(types) == 1 else types}', end=end)
        print(f'Publisher count: {cli.node.count_publishers(topic)}', end=end)
        if args.verbose:
            for endpoint in cli.node.get_publishers_info_by_topic(topic):
                print(endpoint, end=end)
        print(f'Subscription count: {cli.node.count_subscribers(topic)}', end=end)
        if args.verbose:
            for endpoint in cli.node.get_subscriptions_info_by_topic(topic):
                print(endpoint, end=end)
    return 0


def _endpoint_nodes_known(cli: CliNode, topic: str) -> bool:
    endpoints = [*cli.node.get_publishers_info_by_topic(topic),
                 *cli.node.get_subscriptions_info_by_topic(topic)]
    return all(e.node_name != UNKNOWN_NODE_NAME for e in endpoints)


def topic_type(args: argparse.Namespace) -> int:
    """``ros2 topic type TOPIC``: one line per type."""
    topic = topic_name(args.topic_name)
    with CliNode(args) as cli:
        types = cli.wait_for(lambda: cli.topic_types(topic), args.spin_time)
    if not types:
        raise CliError(f"Unknown topic '{topic}'")
    for name in types:
        print(name)
    return 0


def find(args: argparse.Namespace) -> int:
    """``ros2 topic find TYPE [-c]``: topics carrying that type."""
    wanted = full_type_name(args.topic_type)
    with CliNode(args) as cli:
        cli.spin_for(args.spin_time)
        topics = [name for name, types in _visible(cli.node.get_topic_names_and_types(),
                                                     args.include_hidden_topics)
                  if wanted in types]
    if args.count_topics:
        print(len(topics))
    else:
        for name in topics:
            print(name)
    return 0


def _compile_filter(expression: str | None) -> Callable[[Any], bool] | None:
    if not expression:
        return None
    try:
        code = compile(expression, '<filter>', 'eval')
    except SyntaxError as exc:
        raise CliError(f"Invalid filter expression '{expression}': {exc.msg}") from exc

    def accept(m: Any) -> bool:
        return bool(eval(code, {}, {'m': m}))  # noqa: S307 - the user's own expression
    return accept


def _resolve_topic_class(cli: CliNode, topic: str, given: str | None, timeout: float,
                         forever: bool = False) -> Any:
    """The class of ``given``, else of the topic's type once discovered.

    Waits ``timeout`` s for discovery; then, if ``forever``, warns and keeps waiting
    (``ros2 topic hz``), else fails.
    """
    if given:
        return message_class(given)
    types = cli.wait_for(lambda: cli.topic_types(topic), timeout)
    if not types and forever:
        print(f'WARNING: topic [{topic}] does not appear to be published yet', file=sys.stderr)
        types = cli.wait_for(lambda: cli.topic_types(topic), None)
    if not types:
        raise CliError(f"Could not determine the type for the passed topic '{topic}' (not "
                       f'discovered within {timeout:g} s; pass the type as well)')
    if len(types) > 1:
        raise CliError(f"Cannot echo topic '{topic}', as it contains more than one type: "
                       f"[{', '.join(types)}]")
    return message_class(types[0])


def _subscription_qos(cli: CliNode, args: argparse.Namespace, topic: str,
                      lookup: float) -> QoSProfile:
    """Explicit ``--qos-*`` settings, else the preset adapted to the publishers.

    Publishers are those discovered within ``lookup`` s (none: the preset as it is).
    """
    if qos_overridden(args):
        return qos_from_args(args)
    infos = cli.wait_for(lambda: cli.node.get_publishers_info_by_topic(topic), lookup) or []
    profile, notes = adapt_to_publishers(qos_from_args(args), infos)
    for note in notes:
        print(note)
    return profile


def _lost_message(status: Any) -> None:
    print(f'A message was lost!!!\n\ttotal count change:{status.total_count_change}'
          f'\n\ttotal count: {status.total_count}\n---')


def _create_subscription(cli: CliNode, msg_class: Any, topic: str, callback: Callable,
                         qos: QoSProfile, raw: bool, report_lost: bool) -> Any:
    from rclpy.event_handler import SubscriptionEventCallbacks, UnsupportedEventTypeError

    if report_lost:
        try:
            return cli.node.create_subscription(
                msg_class, topic, callback, qos, raw=raw,
                event_callbacks=SubscriptionEventCallbacks(message_lost=_lost_message))
        except UnsupportedEventTypeError:
            pass
    return cli.node.create_subscription(msg_class, topic, callback, qos, raw=raw)


def echo(args: argparse.Namespace) -> int:
    """``ros2 topic echo TOPIC [TYPE]``: YAML (or CSV) per message, then ``---``."""
    field = None
    if args.field is not None:
        field = [name for name in args.field.split('.') if name]
        if not field:
            raise CliError(f"Invalid field value '{args.field}'")
    truncate = None if args.full_length else args.truncate_length
    accept = _compile_filter(args.filter_expr)
    topic = topic_name(args.topic_name)
    deadline = None if args.timeout is None else time.monotonic() + args.timeout
    lookup = args.spin_time if args.timeout is None else min(args.spin_time, args.timeout)
    printed = 0
    done = False

    def show(msg: Any, message_info: Any) -> None:
        nonlocal printed, done
        if done:
            return
        value = msg
        if field is not None and not args.raw:
            try:
                value = field_value(msg, field)
            except AttributeError as exc:
                raise CliError(f"Invalid field {exc}") from None
        if accept is not None and not accept(value):
            return
        if args.once:
            done = True
        printed += 1
        if not is_message(value):
            if args.include_message_info:
                print('---Got new message, message info:---')
                print(message_info)
                print('---Message data:---')
            print(value, end='\n---\n')
            return
        if args.csv:
            text = message_to_csv(value, truncate_length=truncate, no_arr=args.no_arr,
                                  no_str=args.no_str)
            if args.include_message_info:
                text = ','.join(str(x) for x in dict(message_info).values()) + ',' + text
            print(text)
            return
        if args.include_message_info:
            print(yaml.dump(dict(message_info)), end='---\n')
        print(message_to_yaml(value, truncate_length=truncate, no_arr=args.no_arr,
                              no_str=args.no_str, flow_style=args.flow_style), end='---\n')

    with CliNode(args) as cli:
        msg_class = _resolve_topic_class(cli, topic, args.message_type, lookup)
        qos = _subscription_qos(cli, args, topic, lookup)
        _create_subscription(cli, msg_class, topic, show, qos, raw=args.raw,
                             report_lost=not args.no_lost_messages)
        while not done:
            left = 0.1 if deadline is None else deadline - time.monotonic()
            if left <= 0:
                break
            cli.spin_once(min(left, 0.1))
    if args.timeout is not None and printed == 0:
        raise CliError(f'No message received on {topic} within {args.timeout:g} s')
    return 0


def _wait_for_subscriptions(cli: CliNode, publisher: Any, wanted: int,
                            limit: float | None) -> bool:
    start = time.monotonic()
    last_note = None
    while publisher.get_subscription_count() < wanted:
        now = time.monotonic()
        if limit is not None and now - start >= limit:
            return False
        if last_note is None or now - last_note >= 1.0:
            print(f'Waiting for at least {wanted} matching subscription(s)...')
            last_note = now
        cli.spin_once(0.1)
    return True


def _incompatible_qos(event: Any) -> None:
    print(f'Incompatible QoS Policy detected: {qos_policy_name_from_kind(event.last_policy_kind)}')


def pub(args: argparse.Namespace) -> int:
    """``ros2 topic pub TOPIC TYPE [VALUES]``: publish at ``-r`` Hz, ``-1`` once, ``-t`` N."""
    from rclpy.event_handler import PublisherEventCallbacks, UnsupportedEventTypeError

    topic = topic_name(args.topic_name)
    msg_class = message_class(args.message_type)
    try:
        msg = msg_class()
        stamps = fill_message(msg, parse_values(args.values), resolver)
    except (ValuesError, FieldError) as exc:
        raise CliError(str(exc)) from None
    times = 1 if args.once else args.times
    wanted = args.wait_matching_subscriptions
    implicit = wanted is None
    if implicit:
        wanted = 1 if times else 0
    limit = args.max_wait_time_secs
    if limit is None and implicit:
        limit = IMPLICIT_WAIT_TIME
    qos = qos_from_args(args)
    with CliNode(args, name=args.node_name) as cli:
        try:
            publisher = cli.node.create_publisher(
                msg_class, topic, qos,
                event_callbacks=PublisherEventCallbacks(incompatible_qos=_incompatible_qos))
        except UnsupportedEventTypeError:
            publisher = cli.node.create_publisher(msg_class, topic, qos)
        if wanted and not _wait_for_subscriptions(cli, publisher, wanted, limit):
            print(f'WARNING: found {publisher.get_subscription_count()} of {wanted} matching '
                  f'subscription(s) on {topic} after {limit:g} s; publishing anyway',
                  file=sys.stderr)
        print('publisher: beginning loop')
        period = 1.0 / args.rate
        count = 0
        next_time = time.monotonic()
        while times == 0 or count < times:
            now = time.monotonic()
            if now < next_time:
                cli.spin_once(next_time - now)
                continue
            if stamps:
                sec, nanosec = cli.node.get_clock().now().seconds_nanoseconds()
                set_stamps(msg, stamps, sec, nanosec)
            count += 1
            if args.print and count % args.print == 0:
                print(f'publishing #{count}: {msg!r}\n')
            publisher.publish(msg)
            next_time = max(next_time + period, now - period)
        if qos.reliability == ReliabilityPolicy.RELIABLE:
            publisher.wait_for_all_acked(Duration(seconds=max(args.keep_alive, 1.0)))
        cli.spin_for(args.keep_alive)
    return 0


def hz(args: argparse.Namespace) -> int:
    """``ros2 topic hz TOPIC``: average receive rate, printed about once a second."""
    topic = topic_name(args.topic_name)
    accept = _compile_filter(args.filter_expr)
    window = RateWindow(args.window_size)
    with CliNode(args) as cli:
        msg_class = _resolve_topic_class(cli, topic, None, args.spin_time, forever=True)
        infos = cli.wait_for(lambda: cli.node.get_publishers_info_by_topic(topic),
                             args.spin_time) or []
        profile, notes = adapt_to_publishers(_sensor_data(), infos)
        for note in notes:
            print(note)
        clock = Clock(clock_type=ClockType.SYSTEM_TIME) if args.use_wtime \
            else cli.node.get_clock()

        def received(msg: Any) -> None:
            if accept is not None and not accept(msg):
                return
            now = clock.now().nanoseconds
            if now == 0:  # simulation time not started yet
                return
            window.add(now)

        cli.node.create_subscription(msg_class, topic, received, profile,
                                     raw=accept is None)
        while True:
            cli.spin_once(0.1)
            report = window.report()
            if report is not None:
                print(hz_text(*report))


def _sensor_data() -> QoSProfile:
    from rclpy.qos import qos_profile_sensor_data

    return QoSProfile(history=qos_profile_sensor_data.history,
                      depth=qos_profile_sensor_data.depth,
                      reliability=qos_profile_sensor_data.reliability,
                      durability=qos_profile_sensor_data.durability)
