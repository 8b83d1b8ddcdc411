"""``ros2 bag play``: publish a bag's raw CDR bytes at their log times.

Timing: message ``i`` is due at ``t0 + (log_time_i - start) / rate`` on the
monotonic clock. The player sleeps until ``--spin-window`` (1 ms) before it,
then busy-waits, then publishes; the lateness (actual minus due) of every
message is measured and summed up at the end (median, p99, max). The bag is
read ahead into memory (all of it when the selected files are small, else
``--read-ahead-queue-size`` messages, refilled while there is slack), so
reading a chunk rarely delays a message; nothing else runs in the process
(no executor: publishers need none), so no other thread competes for the GIL.

QoS: per topic from the recorded offered profiles (reliable / transient
local only if every recorded publisher was; the largest recorded depth),
overridable with ``--qos-profile-overrides-path``. ``--clock HZ`` publishes
``rosgraph_msgs/Clock`` with the bag time on ``/clock``.
"""

from __future__ import annotations

import argparse
import collections
import signal
import statistics
import time
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import rclpy
import yaml
from rclpy.duration import Duration
from rclpy.node import Node
from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy
from rclpy.signals import SignalHandlerOptions
from rosgraph_msgs.msg import Clock

from vaa_bag import BagMessage, iter_messages, summarize
from vaa_common.ros_cdr import message_class
from vaa_common.ros_node import teardown_watchdog
from vaa_ros2cli.bag.selection import (
    TopicSelector,
    parse_remaps,
    playback_qos,
    resolve_topic,
)
from vaa_ros2cli.bag.stopping import StopFlag

#: Selected bag files up to this size [bytes] are loaded whole before playing.
PRELOAD_LIMIT = 256 * 1024 * 1024
#: Slack [ns] before the next due message that allows reading ahead.
_READ_SLACK_NS = 3_000_000


def _rclpy_qos(spec: dict[str, Any]) -> QoSProfile:
    history = (HistoryPolicy.KEEP_ALL if spec.get('history') == 'keep_all'
               else HistoryPolicy.KEEP_LAST)
    return QoSProfile(
        history=history, depth=max(1, int(spec.get('depth') or 1)),
        reliability=(ReliabilityPolicy.BEST_EFFORT if spec.get('reliability') == 'best_effort'
                     else ReliabilityPolicy.RELIABLE),
        durability=(DurabilityPolicy.TRANSIENT_LOCAL
                    if spec.get('durability') == 'transient_local'
                    else DurabilityPolicy.VOLATILE))


def _overrides(path: str | None) -> dict[str, dict[str, Any]]:
    if not path:
        return {}
    try:
        data = yaml.safe_load(Path(path).read_text(encoding='utf-8')) or {}
    except (OSError, yaml.YAMLError) as exc:
        raise ValueError(f'cannot read --qos-profile-overrides-path {path}: {exc}') from None
    if not isinstance(data, dict) or not all(isinstance(v, dict) for v in data.values()):
        raise ValueError(f'{path} must map topic names to QoS mappings')
    return {resolve_topic(str(k)): v for k, v in data.items()}


class Player:
    """Publishes the selected messages of one bag on schedule.

    Args:
        node: The player node.
        args: The parsed ``ros2 bag play`` arguments.
        stop: Set to stop playing (SIGINT/SIGTERM).
    """

    def __init__(self, node: Node, args: argparse.Namespace, stop: StopFlag) -> None:
        """Read the bag's summary and create one publisher per played topic."""
        self.node = node
        self.args = args
        self.stop = stop
        self.log = node.get_logger()
        self.bag = summarize(args.bag_path)
        named = frozenset(resolve_topic(t) for t in args.topics)
        selector = TopicSelector(
            topics=named, all_topics=not named and not args.regex, regex=args.regex,
            exclude_regex=args.exclude_regex,
            exclude_topics=frozenset(resolve_topic(t) for t in args.exclude_topics),
            include_hidden=True)
        remaps = parse_remaps(args.remap)
        overrides = _overrides(args.qos_profile_overrides_path)
        self.publishers: dict[str, Any] = {}
        self.reliable: list[Any] = []
        for entry in self.bag.topics():
            meta = entry['topic_metadata']
            name = meta['name']
            if not selector.wants(name):
                continue
            try:
                cls = message_class(meta['type'])
            except (ImportError, AttributeError, ValueError):
                self.log.warning(f"Ignoring topic '{name}': type {meta['type']} is not "
                                 'installed')
                continue
            spec = playback_qos(meta.get('offered_qos_profiles') or [])
            spec.update(overrides.get(name, {}))
            publisher = node.create_publisher(cls, remaps.get(name, name), _rclpy_qos(spec))
            self.publishers[name] = publisher
            if spec.get('reliability') != 'best_effort':
                self.reliable.append(publisher)
        if not self.publishers:
            raise ValueError(f'no topic of {args.bag_path} is selected for playback')
        self.clock = None
        if args.clock:
            self.clock = node.create_publisher(Clock, '/clock', QoSProfile(
                depth=1, reliability=ReliabilityPolicy.RELIABLE))
        self.clock_period_ns = int(1e9 / args.clock) if args.clock else 0
        self.lateness: list[int] = []
        self.played = 0
        self._loaded: list[BagMessage] | None = None

    # --- reading ----------------------------------------------------------------------------

    def _window(self) -> tuple[int, int | None]:
        start = int(self.bag.info['starting_time']['nanoseconds_since_epoch'])
        first = start + int(round(self.args.start_offset * 1e9))
        last = None
        if self.args.playback_duration >= 0:
            last = first + int(round(self.args.playback_duration * 1e9)) + 1
        return first, last

    def _source(self) -> Iterator[BagMessage]:
        if self._loaded is not None:
            return iter(self._loaded)
        first, last = self._window()
        return iter_messages(self.args.bag_path, topics=list(self.publishers), start_ns=first,
                             end_ns=last)

    def preload(self) -> None:
        """Load every selected message into memory when the bag is small enough."""
        if self.bag.bag_size <= PRELOAD_LIMIT:
            self._loaded = list(self._source())

    # --- timing -----------------------------------------------------------------------------

    def _publish_clock(self, wall_ns: int, anchor_wall: int, anchor_bag: int) -> None:
        bag_ns = anchor_bag + int((wall_ns - anchor_wall) * self.args.rate)
        msg = Clock()
        msg.clock.sec, msg.clock.nanosec = divmod(bag_ns, 1_000_000_000)
        self.clock.publish(msg)

    def _wait_until(self, due: int, state: dict[str, int], refill: Any) -> bool:
        """Sleep, then spin, until ``due`` (monotonic ns); publish clock ticks on the way.

        Returns:
            False if playback was stopped meanwhile.
        """
        spin_ns = int(self.args.spin_window * 1e6)
        while True:
            now = time.monotonic_ns()
            tick = state['next_tick'] if self.clock is not None else None
            if tick is not None and tick <= min(due, now):
                self._publish_clock(tick, state['anchor_wall'], state['anchor_bag'])
                state['next_tick'] = tick + self.clock_period_ns
                continue
            wake = due if tick is None else min(due, tick)
            remaining = wake - now
            if remaining <= 0:
                return True
            if remaining > _READ_SLACK_NS + spin_ns and refill():
                continue
            if remaining > spin_ns:
                if self.stop.wait((remaining - spin_ns) / 1e9):
                    return False
                continue
            while time.monotonic_ns() < wake:
                pass

    def play_once(self) -> bool:
        """Play the selected messages once; return False if stopped."""
        first, _ = self._window()
        source = self._source()
        buffer: collections.deque[BagMessage] = collections.deque()
        ahead = max(1, self.args.read_ahead_queue_size)

        def refill() -> bool:
            if len(buffer) >= ahead:
                return False
            message = next(source, None)
            if message is None:
                return False
            buffer.append(message)
            return True

        while len(buffer) < ahead and refill():
            pass
        anchor_wall = time.monotonic_ns()
        state = {'anchor_wall': anchor_wall, 'anchor_bag': first, 'next_tick': anchor_wall}
        rate = self.args.rate
        publishers, lateness = self.publishers, self.lateness
        while buffer or refill():
            message = buffer.popleft()
            due = anchor_wall + int((message.log_time_ns - first) / rate)
            if not self._wait_until(due, state, refill):
                return False
            lateness.append(time.monotonic_ns() - due)
            publishers[message.topic].publish(message.data)
            self.played += 1
            if self.stop.is_set():
                return False
        return True

    def finish(self) -> None:
        """Wait (bounded) until reliable subscribers acknowledged everything."""
        timeout_ms = self.args.wait_for_all_acked
        if timeout_ms >= 0:
            deadline = Duration(nanoseconds=int(timeout_ms * 1e6))
            for publisher in self.reliable:
                publisher.wait_for_all_acked(deadline)
        time.sleep(0.2)  # best-effort samples still in the middleware's send queue

    def report(self, seconds: float) -> str:
        """The closing line: messages played and the timing error."""
        late = sorted(abs(x) for x in self.lateness)
        if not late:
            return 'Played 0 messages'
        p99 = late[min(len(late) - 1, int(0.99 * len(late)))]
        return (f'Played {self.played} messages on {len(self.publishers)} topic(s) in '
                f'{seconds:.2f} s; timing error median {statistics.median(late) / 1e3:.1f} us, '
                f'p99 {p99 / 1e3:.1f} us, max {late[-1] / 1e3:.1f} us')


def run(args: argparse.Namespace) -> int:
    """Play the bag (looping with ``-l`` until SIGINT/SIGTERM). Returns the exit code."""
    stop = StopFlag()
    previous = {s: signal.signal(s, stop.set) for s in (signal.SIGINT, signal.SIGTERM)}
    try:
        rclpy.init(signal_handler_options=SignalHandlerOptions.NO)
        node = Node('rosbag2_player')
        player = Player(node, args, stop)
        player.preload()
        player.log.info(f'Set rate to {args.rate:g}')
        if args.delay and stop.wait(args.delay):
            return 0
        started = time.monotonic()
        while player.play_once() and args.loop and not stop.is_set():
            pass
        elapsed = time.monotonic() - started
        if not stop.is_set():
            player.finish()
        print(player.report(elapsed), flush=True)
        with teardown_watchdog():
            node.destroy_node()
            rclpy.try_shutdown()
    finally:
        rclpy.try_shutdown()
        for sig, handler in previous.items():
            signal.signal(sig, handler)
    return 0

