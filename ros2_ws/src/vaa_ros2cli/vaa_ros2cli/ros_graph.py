"""The node a ``ros2`` verb runs, graph discovery waits, and QoS from the ``--qos-*`` options.

There is no ros2 daemon here: each verb creates a hidden node ``_ros2cli_<pid>`` (or the
``--node-name`` of ``pub``), waits for DDS discovery as long as ``--spin-time`` says, and
destroys it on exit.
"""

from __future__ import annotations

import argparse
import os
import time
from collections.abc import Callable
from typing import Any, TypeVar

import rclpy
from rclpy.duration import Duration
from rclpy.exceptions import NameValidationException
from rclpy.executors import ExternalShutdownException, SingleThreadedExecutor
from rclpy.node import Node
from rclpy.parameter import Parameter
from rclpy.qos import (
    DurabilityPolicy,
    HistoryPolicy,
    LivelinessPolicy,
    QoSPresetProfiles,
    QoSProfile,
    ReliabilityPolicy,
)

from vaa_common.ros_node import teardown_watchdog
from vaa_ros2cli.common import CliError, absolute_name, join_name

T = TypeVar('T')

#: After a lookup found what it waited for, keep discovering this long for the rest.
SETTLE_TIME = 0.3


def _one_line(exc: BaseException) -> str:
    """The first line of an rclpy name error (they add the name and a caret below)."""
    return str(exc).strip().splitlines()[0].rstrip(':')


def topic_name(text: str) -> str:
    """The absolute topic name for ``text``, checked with rclpy's rules.

    Raises:
        CliError: not a valid topic name (one line saying why).
    """
    from rclpy.validate_full_topic_name import validate_full_topic_name

    name = absolute_name(text)
    try:
        validate_full_topic_name(name)
    except NameValidationException as exc:
        raise CliError(f"{_one_line(exc)}: '{name}'") from None
    return name


class CliNode:
    """Context manager: rclpy context, the verb's node and an executor to spin it."""

    def __init__(self, args: argparse.Namespace, name: str | None = None) -> None:
        """Node ``name`` (default ``_ros2cli_<pid>``, hidden); ``args.use_sim_time`` honoured."""
        self.name = name or f'_ros2cli_{os.getpid()}'
        self.use_sim_time = bool(getattr(args, 'use_sim_time', False))
        self.node: Node
        self.executor: SingleThreadedExecutor

    def __enter__(self) -> CliNode:
        """Initialise rclpy and create the node."""
        from rclpy.validate_node_name import validate_node_name

        try:
            validate_node_name(self.name)
        except NameValidationException as exc:
            raise CliError(f"{_one_line(exc)}: '{self.name}'") from None
        rclpy.init(args=[])
        overrides = [Parameter('use_sim_time', Parameter.Type.BOOL, True)] \
            if self.use_sim_time else []
        try:
            self.node = rclpy.create_node(self.name, start_parameter_services=False,
                                          parameter_overrides=overrides)
        except Exception:
            rclpy.try_shutdown()
            raise
        self.executor = SingleThreadedExecutor()
        self.executor.add_node(self.node)
        return self

    def __exit__(self, exc_type: type[BaseException] | None, exc: BaseException | None,
                 *_: object) -> None:
        """Destroy the node and shut rclpy down.

        Raises:
            KeyboardInterrupt: instead of the error a verb hit because SIGINT/SIGTERM shut
                the context down under it (rclpy's signal handler does that).
            CliError: instead of rclpy's multi-line report of an invalid topic or node name.
        """
        interrupted = exc_type is not None and not rclpy.ok()
        with teardown_watchdog():
            try:
                self.executor.shutdown(timeout_sec=1.0)
                self.node.destroy_node()
            finally:
                rclpy.try_shutdown()
        if interrupted and not issubclass(exc_type, KeyboardInterrupt):
            raise KeyboardInterrupt
        if isinstance(exc, NameValidationException):
            raise CliError(_one_line(exc)) from exc

    def spin_once(self, timeout: float) -> None:
        """Run ready callbacks, waiting at most ``timeout`` s.

        Raises:
            KeyboardInterrupt: the context was shut down (Ctrl-C).
        """
        if not rclpy.ok():
            raise KeyboardInterrupt
        try:
            self.executor.spin_once(timeout_sec=max(0.0, timeout))
        except ExternalShutdownException:
            raise KeyboardInterrupt from None

    def spin_for(self, seconds: float) -> None:
        """Spin (discovering the graph) for ``seconds``."""
        deadline = time.monotonic() + seconds
        while (left := deadline - time.monotonic()) > 0:
            self.spin_once(min(left, 0.1))

    def wait_for(self, probe: Callable[[], T | None], timeout: float | None,
                 settle: float = SETTLE_TIME) -> T | None:
        """Poll ``probe`` until it returns something truthy, or ``timeout`` s pass.

        Once found, spin ``settle`` s more and probe again (the rest of the graph arrives
        with it). ``timeout`` None waits forever. Returns the last probe.
        """
        deadline = None if timeout is None else time.monotonic() + timeout
        while True:
            found = probe()
            if found:
                if settle > 0:
                    self.spin_for(settle)
                    found = probe() or found
                return found
            if deadline is not None and time.monotonic() >= deadline:
                return found
            self.spin_once(0.05 if deadline is None else min(0.05, deadline - time.monotonic()))

    def topic_types(self, topic: str) -> list[str]:
        """Types of ``topic`` in the graph now (empty if unknown)."""
        for name, types in self.node.get_topic_names_and_types():
            if name == topic:
                return list(types)
        return []

    def node_names(self, include_hidden: bool = False) -> list[str]:
        """Fully qualified names of the nodes in the graph now (sorted, duplicates kept)."""
        return sorted(join_name(ns, name)
                      for name, ns in self.node.get_node_names_and_namespaces()
                      if include_hidden or not name.startswith('_'))


def _copy(profile: QoSProfile) -> QoSProfile:
    return QoSProfile(history=profile.history, depth=profile.depth,
                      reliability=profile.reliability, durability=profile.durability,
                      lifespan=profile.lifespan, deadline=profile.deadline,
                      liveliness=profile.liveliness,
                      liveliness_lease_duration=profile.liveliness_lease_duration,
                      avoid_ros_namespace_conventions=profile.avoid_ros_namespace_conventions)


def qos_overridden(args: argparse.Namespace) -> bool:
    """Whether the user set a ``--qos-*`` policy (which turns off adapting to publishers)."""
    return any(getattr(args, name, None) is not None for name in (
        'qos_reliability', 'qos_durability', 'qos_depth', 'qos_history', 'qos_liveliness',
        'qos_liveliness_lease_duration_seconds'))


def qos_from_args(args: argparse.Namespace) -> QoSProfile:
    """``--qos-profile`` preset with the ``--qos-*`` overrides applied (a fresh profile)."""
    profile = _copy(QoSPresetProfiles.get_from_short_key(args.qos_profile))
    if args.qos_history is not None:
        profile.history = HistoryPolicy.get_from_short_key(args.qos_history)
    if args.qos_reliability is not None:
        profile.reliability = ReliabilityPolicy.get_from_short_key(args.qos_reliability)
    if args.qos_durability is not None:
        profile.durability = DurabilityPolicy.get_from_short_key(args.qos_durability)
    if args.qos_liveliness is not None:
        profile.liveliness = LivelinessPolicy.get_from_short_key(args.qos_liveliness)
    if args.qos_liveliness_lease_duration_seconds is not None:
        profile.liveliness_lease_duration = Duration(
            seconds=args.qos_liveliness_lease_duration_seconds)
    if args.qos_depth is not None:
        profile.depth = args.qos_depth
    elif (profile.durability == DurabilityPolicy.TRANSIENT_LOCAL
          and profile.history == HistoryPolicy.KEEP_LAST):
        profile.depth = 1  # a latched topic keeps the last message, as ros2cli does
    return profile


def adapt_to_publishers(profile: QoSProfile, infos: list[Any]) -> tuple[QoSProfile, list[str]]:
    """Reliable / transient local only if every publisher offers it (ros2cli's rule).

    Returns:
        The profile and the notes to print when only some publishers offer a policy.
    """
    notes: list[str] = []
    if not infos:
        return profile, notes
    reliable = sum(i.qos_profile.reliability == ReliabilityPolicy.RELIABLE for i in infos)
    latched = sum(i.qos_profile.durability == DurabilityPolicy.TRANSIENT_LOCAL for i in infos)
    if reliable == len(infos):
        profile.reliability = ReliabilityPolicy.RELIABLE
    else:
        if reliable:
            notes.append('Some, but not all, publishers are offering '
                         'QoSReliabilityPolicy.RELIABLE. Falling back to '
                         'QoSReliabilityPolicy.BEST_EFFORT as it will connect to all publishers')
        profile.reliability = ReliabilityPolicy.BEST_EFFORT
    if latched == len(infos):
        profile.durability = DurabilityPolicy.TRANSIENT_LOCAL
    else:
        if latched:
            notes.append('Some, but not all, publishers are offering '
                         'QoSDurabilityPolicy.TRANSIENT_LOCAL. Falling back to '
                         'QoSDurabilityPolicy.VOLATILE as it will connect to all publishers')
        profile.durability = DurabilityPolicy.VOLATILE
    return profile, notes
