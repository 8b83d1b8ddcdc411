"""``ros2 bag record``: raw subscriptions -> a queue -> a writer thread -> a rosbag2 MCAP bag.

How it works, and why:

* Discovery: a timer (``--polling-interval``, 100 ms) lists the graph's
  topics and subscribes to the selected ones once they have a publisher
  (its offered QoS decides the subscription's), as rosbag2 does; with only
  named topics it stops once all are subscribed. The offered profiles of
  all publishers and their type hash are recorded per topic.
* Subscription QoS: best effort if any publisher is best effort, transient
  local only if all are, keep last 5000 (a deep reader queue: 1 s at 5 kHz).
* Receiving: the recorded topics are subscribed by a second, hidden node
  (``_NAME_rx``) that no executor spins. A receiver thread takes, every
  ``_POLL_PERIOD`` (25 ms), everything waiting in every subscription (the
  readers keep up to 5000 messages each), and looks at their QoS events
  once a second: no per-message wake-up, no wait set (rmw_fastrtps builds
  and tears one down per wait, per entity), none of the executor's
  per-callback machinery. Measured on the 2-core build machine, 7 topics
  at 200 Hz: the recorder used 19-22 % of a core with per-subscription
  callbacks in the SingleThreadedExecutor, 15 % waiting on a wait set of
  its own, and 9 % polling (rclpy 7.1.6's events executor gets
  15 %, but it fails on a callback that asks for the message info, which
  the loss accounting needs). Polling every 25 ms instead of 10 ms, and
  writing every 50 ms instead of 10 ms, took `vaa bench bag`'s graph-rate
  recorder CPU from 25-27 % to 22-24 % of a core, still with no loss at
  5 kHz (a 25 ms poll there takes 125 messages, of 5000 kept). Each message
  is taken as CDR ``bytes`` with the middleware's message info (receive
  time -> MCAP log_time, source time -> publish_time) and only appended
  to a queue: the receiver never waits for the disk. The recorder node
  itself (discovery and publisher timers, parameters, ``/clock``) spins
  in an ordinary executor.
* A writer thread owns the :class:`vaa_bag.BagWriter`: every 50 ms it
  writes all that is queued (splitting as configured), and it closes the
  open chunk every ``--flush-interval`` so a SIGKILL loses at most that much.
* Nothing is lost silently. Per topic: received, written, dropped by a
  full queue (``--max-cache-size``), reported lost by the middleware (the
  message-lost QoS event), and gaps in the publisher's publication sequence
  numbers (single-publisher topics: this also catches what a reader history
  overwrote, which Fast DDS does not report; the matched publishers are
  counted at every take, and numbers are compared only once the count has
  stayed at one for 0.5 s, so publishers joining and leaving are never
  taken for gaps). Losses are warned about within a second and summed up
  at the end.
* SIGINT / SIGTERM: stop the executor, take what is still waiting in the
  subscriptions, write everything queued, close the bag, print the summary.
"""

from __future__ import annotations

import argparse
import functools
import queue
import re
import signal
import sys
import threading
import time
from dataclasses import dataclass, field
from datetime import datetime
from pathlib import Path
from typing import Any

import rclpy
import yaml
from rclpy._rclpy_pybind11 import InvalidHandle
from rclpy.event_handler import SubscriptionEventCallbacks
from rclpy.executors import SingleThreadedExecutor
from rclpy.impl.implementation_singleton import rclpy_implementation as _rclpy
from rclpy.node import Node
from rclpy.parameter import Parameter
from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy
from rclpy.signals import SignalHandlerOptions

from vaa_bag import INFINITE_NS, BagError, BagWriter, QosProfile, message_definition
from vaa_bag.writer import DEFAULT_CHUNK_SIZE
from vaa_common.ros_cdr import message_class
from vaa_common.ros_node import teardown_watchdog
from vaa_ros2cli.bag.selection import (
    SequenceTracker,
    TopicCounts,
    TopicSelector,
    parse_custom_data,
    resolve_topic,
    subscription_qos,
)
from vaa_ros2cli.bag.stopping import StopFlag

#: Messages one callback takes from its subscription at most before yielding.
DRAIN_LIMIT = 1000
#: The writer thread wakes up this often [s] and writes everything queued.
_WRITER_PERIOD = 0.05
#: The receiver takes what waits in every subscription this often [s].
_POLL_PERIOD = 0.025
#: ... and looks at their QoS events (message lost, incompatible QoS) this often [s].
_EVENT_PERIOD = 1.0
_HASH = re.compile(r'^RIHS01_[0-9a-f]{64}$')
_ZERO_HASH = 'RIHS01_' + '0' * 64
_STOP = object()
_CHOICES = {
    'history': ('system_default', 'keep_last', 'keep_all', 'unknown'),
    'reliability': ('system_default', 'reliable', 'best_effort', 'unknown'),
    'durability': ('system_default', 'transient_local', 'volatile', 'unknown'),
    'liveliness': ('system_default', 'automatic', 'manual_by_topic', 'unknown'),
}


def offered_profile(qos: QoSProfile) -> QosProfile:
    """The rosbag2 metadata form of a publisher's offered rclpy profile (all fields).

    Args:
        qos: ``TopicEndpointInfo.qos_profile`` of a publisher.

    Returns:
        The :class:`vaa_bag.QosProfile` (unknown enum values -> ``unknown``,
        infinite durations -> ``INFINITE_NS``).
    """
    def policy(kind: str, value: Any) -> str:
        name = getattr(value, 'name', str(value)).lower()
        return name if name in _CHOICES[kind] else 'unknown'

    def duration(value: Any) -> int:
        ns = int(value.nanoseconds)
        return INFINITE_NS if ns < 0 or ns > INFINITE_NS else ns

    return QosProfile(
        history=policy('history', qos.history), depth=max(0, int(qos.depth)),
        reliability=policy('reliability', qos.reliability),
        durability=policy('durability', qos.durability),
        deadline_ns=duration(qos.deadline), lifespan_ns=duration(qos.lifespan),
        liveliness=policy('liveliness', qos.liveliness),
        liveliness_lease_duration_ns=duration(qos.liveliness_lease_duration),
        avoid_ros_namespace_conventions=bool(qos.avoid_ros_namespace_conventions))


def _never_called(data: bytes) -> None:
    """The callback of a recorded topic's subscription: nothing spins its node."""


class _EventPoll:
    """The QoS event handlers of the recorded subscriptions, in a wait set of their own."""

    def __init__(self, context: Any, subscriptions: list) -> None:
        self.count = len(subscriptions)
        self.handlers = [h for sub in subscriptions for h in sub.event_handlers]
        with context.handle:
            self.wait_set = _rclpy.WaitSet(0, 0, 0, 0, 0, len(self.handlers), context.handle)

    def poll(self) -> None:
        """Take and handle every event that is ready now (no waiting)."""
        if not self.handlers:
            return
        self.wait_set.clear_entities()
        for handler in self.handlers:
            handler.add_to_wait_set(self.wait_set)
        self.wait_set.wait(0)
        for handler in self.handlers:
            if handler.is_ready(self.wait_set):
                data = handler.take_data()
                if data is not None:
                    handler.callback(data)


@dataclass
class _Subscribed:
    """One recorded topic."""

    name: str
    type_name: str
    reliable: bool
    counts: TopicCounts = field(default_factory=TopicCounts)
    tracker: SequenceTracker = field(default_factory=SequenceTracker)
    subscription: Any = None
    warned_qos: bool = False
    broken: bool = False


class Recorder:
    """The recording machinery around one node and one :class:`BagWriter`.

    Args:
        node: The recorder node (not yet spinning).
        bag: The open bag (owned by the writer thread from :meth:`start` on).
        selector: Which topics to record.
        max_cache: Queue bound [bytes]; 0 = unbounded.
        flush_interval: Close the open chunk at least this often [s]; 0 = never early.
        polling_interval: Discovery period [s].
        discovery: Keep discovering after the first pass.
        use_sim_time: Log times from the node clock (``/clock``) instead of the receive time.
    """

    def __init__(self, node: Node, bag: BagWriter, selector: TopicSelector, max_cache: int,
                 flush_interval: float, polling_interval: float, discovery: bool,
                 use_sim_time: bool) -> None:
        """Prepare; nothing runs before :meth:`start`."""
        self.node = node
        self.bag = bag
        self.selector = selector
        self.max_cache = max_cache
        self.flush_interval = flush_interval
        self.use_sim_time = use_sim_time
        self.log = node.get_logger()
        self.queue: queue.SimpleQueue = queue.SimpleQueue()
        self.topics: dict[str, _Subscribed] = {}
        self.ignored: set[str] = set()
        self.bytes_in = 0     # only the executor thread adds
        self.bytes_out = 0    # only the writer thread adds
        self.error: str | None = None
        self._reported: dict[str, int] = {}
        # The recorded topics' subscriptions belong to a node no executor spins: the
        # receiver thread takes their messages (see the module docstring).
        self.rx_node = Node(f'_{node.get_name()}_rx', namespace=node.get_namespace(),
                            context=node.context)
        self._executor = SingleThreadedExecutor()
        self._executor.add_node(node)
        self._spin_thread = threading.Thread(target=self._spin, name='bag-spin', daemon=True)
        self._receiving = True
        self._receiver = threading.Thread(target=self._receive_loop, name='bag-receive',
                                          daemon=True)
        self._writer = threading.Thread(target=self._write_loop, name='bag-writer', daemon=True)
        self._discovery_timer = node.create_timer(max(polling_interval, 0.01), self._discover)
        self._discovery = discovery
        self._publisher_timer = node.create_timer(1.0, self._check_publishers)

    # --- lifecycle --------------------------------------------------------------------------

    def start(self) -> None:
        """Start the writer thread and spin the node in a background thread."""
        self._writer.start()
        self._receiver.start()
        self._spin_thread.start()
        self.log.info('Listening for topics...')
        self.log.info('Recording...')

    def _spin(self) -> None:
        try:
            self._executor.spin()
        except Exception as exc:  # a shut-down context ends spin with varied types
            if rclpy.ok():
                self.error = f'executor stopped: {exc}'

    def stop(self) -> None:
        """Stop receiving, write everything received, close the bag."""
        self._executor.shutdown(timeout_sec=5.0)
        self._spin_thread.join(timeout=5.0)
        self._receiving = False
        self._receiver.join(timeout=5.0)
        for entry in list(self.topics.values()):
            self._drain(entry, limit=None)
        self.queue.put(_STOP)
        self._writer.join()
        try:
            self.bag.close()
        except (BagError, OSError) as exc:
            self.error = self.error or f'cannot finish the bag: {exc}'

    # --- discovery --------------------------------------------------------------------------

    def _ignore(self, name: str, why: str) -> None:
        self.ignored.add(name)
        self.log.warning(f"Not recording topic '{name}': {why}")

    def _discover(self) -> None:
        try:
            names_and_types = self.node.get_topic_names_and_types()
        except Exception:  # the context is shutting down
            return
        for name, types in names_and_types:
            if name in self.topics or name in self.ignored or not self.selector.wants(name):
                continue
            if len(types) != 1:
                self._ignore(name, f'it has several types ({", ".join(types)})')
                continue
            infos = self.node.get_publishers_info_by_topic(name)
            if infos:
                self._subscribe(name, types[0], infos)
        wanted = self.selector.topics
        done = self.selector.explicit_only and all(
            t in self.topics or t in self.ignored for t in wanted)
        if done or not self._discovery:
            if done:
                self.log.info('All requested topics are subscribed. Stopping discovery...')
            self._discovery_timer.cancel()

    def _subscribe(self, name: str, type_name: str, infos: list) -> None:
        try:
            cls = message_class(type_name)
            message_definition(type_name)
        except (ImportError, AttributeError, ValueError, BagError) as exc:
            self._ignore(name, f'type {type_name} is not installed ({exc})')
            return
        offered = [offered_profile(i.qos_profile) for i in infos]
        hashes = {str(i.topic_type_hash) for i in infos}
        digest = hashes.pop() if len(hashes) == 1 else None
        if digest is not None and (not _HASH.match(digest) or digest == _ZERO_HASH):
            digest = None
        wanted = subscription_qos([p.to_dict() for p in offered])
        reliable = wanted['reliability'] == 'reliable'
        qos = QoSProfile(
            history=HistoryPolicy.KEEP_LAST, depth=wanted['depth'],
            reliability=ReliabilityPolicy.RELIABLE if reliable else ReliabilityPolicy.BEST_EFFORT,
            durability=(DurabilityPolicy.TRANSIENT_LOCAL
                        if wanted['durability'] == 'transient_local'
                        else DurabilityPolicy.VOLATILE))
        entry = _Subscribed(name, type_name, reliable)
        entry.tracker.start(len(infos))
        self.topics[name] = entry
        self.queue.put((None, functools.partial(self._register, entry, offered, digest)))
        events = SubscriptionEventCallbacks(
            message_lost=functools.partial(self._on_lost, entry),
            incompatible_qos=functools.partial(self._on_incompatible, entry))
        # The callback is never called: nothing spins rx_node; the receiver takes the messages.
        entry.subscription = self.rx_node.create_subscription(
            cls, name, _never_called, qos, raw=True, event_callbacks=events)
        self.log.info(f"Subscribed to topic '{name}'")

    def _register(self, entry: _Subscribed, offered: list[QosProfile],
                  digest: str | None) -> None:
        """Writer thread: register a topic in the bag."""
        try:
            self.bag.add_topic(entry.name, entry.type_name, offered, digest)
        except BagError as exc:
            entry.broken = True
            self.log.error(f"Cannot record topic '{entry.name}': {exc}")

    def _check_publishers(self) -> None:
        """Once a second: a best-effort publisher that a reliable recording cannot hear."""
        for entry in list(self.topics.values()):
            try:
                infos = self.node.get_publishers_info_by_topic(entry.name)
            except Exception:  # the context is shutting down
                return
            if entry.reliable and not entry.warned_qos and any(
                    i.qos_profile.reliability == ReliabilityPolicy.BEST_EFFORT for i in infos):
                entry.warned_qos = True
                self.log.warning(f"A best-effort publisher joined '{entry.name}', which is "
                                 'recorded reliable: its messages cannot be received')

    def _on_lost(self, entry: _Subscribed, status: Any) -> None:
        entry.counts.rmw_lost += int(status.total_count_change)

    def _on_incompatible(self, entry: _Subscribed, status: Any) -> None:
        self.log.warning(f"Incompatible QoS with a publisher of '{entry.name}' "
                         f'(policy {status.last_policy_kind}): it is not recorded')

    # --- receiving --------------------------------------------------------------------------

    def _accept(self, entry: _Subscribed, data: bytes, info: dict) -> None:
        counts = entry.counts
        counts.received += 1
        counts.sequence_gaps += entry.tracker.observe(info.get('publication_sequence_number'))
        if self.use_sim_time:
            recv = self.node.get_clock().now().nanoseconds
        else:
            recv = info.get('received_timestamp') or time.time_ns()
        if self.error is not None or entry.broken:
            counts.write_failed += 1
            return
        if self.max_cache and self.bytes_in - self.bytes_out > self.max_cache:
            counts.queue_dropped += 1
            return
        self.bytes_in += len(data)
        self.queue.put((entry.name, data, recv, info.get('source_timestamp') or recv))

    def _drain(self, entry: _Subscribed, limit: int | None) -> None:
        """Take what is waiting in a subscription (all of it when ``limit`` is None)."""
        sub = entry.subscription
        if sub is None:
            return
        taken_count = 0
        try:
            with sub.handle:
                while limit is None or taken_count < limit:
                    taken = sub.handle.take_message(sub.msg_type, True)
                    if taken is None:
                        return
                    if taken_count == 0:
                        # Sequence numbers are compared only while one publisher is matched
                        # (SequenceTracker); one that joined was matched before its first
                        # message arrived.
                        entry.tracker.publishers_now(sub.handle.get_publisher_count(),
                                                     time.monotonic())
                    self._accept(entry, taken[0], taken[1])
                    taken_count += 1
        except (InvalidHandle, RuntimeError):
            return

    def _receive_loop(self) -> None:
        """Receiver thread: every ``_POLL_PERIOD`` take what waits in every subscription.

        No wait set for the messages: polling 30 subscriptions costs a few
        microseconds each, less than an rmw wait over them and their QoS
        events (which Fast DDS builds and tears down per wait). The QoS
        events (message lost, incompatible QoS) are polled once a second.
        """
        context = self.node.context
        next_events = time.monotonic() + _EVENT_PERIOD
        events: _EventPoll | None = None
        try:
            while self._receiving and context.ok():
                time.sleep(_POLL_PERIOD)
                entries = list(self.topics.values())
                for entry in entries:
                    self._drain(entry, DRAIN_LIMIT)
                if time.monotonic() >= next_events:
                    next_events = time.monotonic() + _EVENT_PERIOD
                    subscriptions = [e.subscription for e in entries
                                     if e.subscription is not None]
                    if events is None or events.count != len(subscriptions):
                        events = _EventPoll(context, subscriptions)
                    events.poll()
        except Exception as exc:  # a shut-down context ends the loop with varied types
            if rclpy.ok() and self._receiving:
                self.error = f'receiver stopped: {exc}'

    # --- writing ----------------------------------------------------------------------------

    def _write_loop(self) -> None:
        """Writer thread: every ``_WRITER_PERIOD`` write all that is queued, flush on schedule.

        Waking once per period rather than once per message keeps the two
        threads from trading the GIL at the message rate.
        """
        bag, get = self.bag, self.queue.get_nowait
        topics = self.topics
        interval = self.flush_interval
        last_flush = time.monotonic()
        while True:
            time.sleep(_WRITER_PERIOD)
            while True:
                try:
                    item = get()
                except queue.Empty:
                    break
                if item is _STOP:
                    return
                name = item[0]
                if name is None:
                    item[1]()
                    continue
                entry = topics[name]
                if self.error is None and not entry.broken:
                    try:
                        bag.write(name, item[1], item[2], item[3])
                        entry.counts.written += 1
                    except BagError as exc:
                        self.error = str(exc)
                        entry.counts.write_failed += 1
                        self.log.error(f'Cannot write the bag: {exc}')
                else:
                    entry.counts.write_failed += 1
                self.bytes_out += len(item[1])
            if interval and time.monotonic() - last_flush >= interval:
                last_flush = time.monotonic()
                if self.error is None:
                    try:
                        bag.flush()
                    except OSError as exc:
                        self.error = f'cannot write the bag: {exc}'

    # --- reporting --------------------------------------------------------------------------

    def report_progress(self, period: float) -> None:
        """Warn about messages lost since the last call, and about a growing backlog."""
        news = []
        for name, entry in list(self.topics.items()):
            lost = entry.counts.lost
            before = self._reported.get(name, 0)
            if lost > before:
                c = entry.counts
                why = ', '.join(f'{n} {what}' for n, what in (
                    (c.queue_dropped, 'queue full'), (c.rmw_lost, 'reported by the middleware'),
                    (c.sequence_gaps, 'publisher sequence gaps'),
                    (c.write_failed, 'write failed')) if n)
                news.append(f'{name} {lost - before} ({why} so far)')
                self._reported[name] = lost
        if news:
            self.log.warning(f'Messages lost in the last {period:.0f} s: ' + '; '.join(news))
        backlog = self.bytes_in - self.bytes_out
        if self.max_cache and backlog > self.max_cache // 2:
            self.log.warning(f'The writer is falling behind: {backlog / 2**20:.1f} MiB queued '
                             f'(limit {self.max_cache / 2**20:.0f} MiB)')

    def summary(self) -> list[str]:
        """The closing report: per topic and total counts, then where the bag is."""
        lines = [f'Recording stopped: {self.bag.path}']
        total = TopicCounts()
        for name in sorted(self.topics):
            c = self.topics[name].counts
            lines.append(f'  {name}: received {c.received}, written {c.written}, lost {c.lost}')
            for key in ('received', 'written', 'queue_dropped', 'rmw_lost', 'sequence_gaps',
                        'write_failed'):
                setattr(total, key, getattr(total, key) + getattr(c, key))
        lost = sum(self.topics[n].counts.lost for n in self.topics)
        lines.append(f'Total: received {total.received}, written {total.written}, lost {lost} '
                     f'(queue full {total.queue_dropped}, middleware-reported '
                     f'{total.rmw_lost}, publisher sequence gaps {total.sequence_gaps}, '
                     f'write failed {total.write_failed})')
        size = sum((self.bag.path / f).stat().st_size for f in self.bag.files
                   if (self.bag.path / f).exists())
        lines.append(f'Bag: {len(self.bag.files)} file(s), {size / 2**20:.2f} MiB, '
                     f'{len(self.topics)} topic(s)')
        return lines


def _storage_options(args: argparse.Namespace) -> dict[str, Any]:
    """BagWriter keyword arguments from the storage/compression options."""
    options: dict[str, Any] = {'chunk_size': DEFAULT_CHUNK_SIZE, 'compression': None}
    if args.storage_preset_profile in ('zstd_fast', 'zstd_small'):
        options['compression'] = 'zstd'
    if args.storage_config_file:
        path = Path(args.storage_config_file)
        try:
            config = yaml.safe_load(path.read_text(encoding='utf-8')) or {}
        except (OSError, yaml.YAMLError) as exc:
            raise ValueError(f'cannot read --storage-config-file {path}: {exc}') from None
        if not isinstance(config, dict):
            raise ValueError(f'--storage-config-file {path} is not a YAML mapping')
        for key, value in config.items():
            if key == 'chunkSize':
                if not isinstance(value, int) or isinstance(value, bool) or value <= 0:
                    raise ValueError(f'chunkSize in {path} must be a positive integer')
                options['chunk_size'] = value
            elif key == 'compression':
                if str(value).lower() not in ('none', 'zstd'):
                    raise ValueError(f'compression {value!r} in {path} is not supported '
                                     '(None or Zstd)')
                options['compression'] = 'zstd' if str(value).lower() == 'zstd' else None
            else:
                print(f'ros2 bag record: warning: storage option {key!r} is ignored',
                      file=sys.stderr)
    if args.compression_mode == 'message':
        raise ValueError('--compression-mode message is not supported; use --compression-mode '
                         'file or --storage-preset-profile zstd_fast')
    if args.compression_mode == 'file':
        if args.compression_format != 'zstd':
            raise ValueError('--compression-mode file needs --compression-format zstd')
        options['file_compression'] = 'zstd'
    elif args.compression_format:
        raise ValueError('--compression-format needs --compression-mode file')
    options['max_bag_size'] = args.max_bag_size
    options['max_bag_duration_ns'] = int(round(args.max_bag_duration * 1e9))
    custom = parse_custom_data(args.custom_data)
    options['custom_data'] = custom or None
    return options


def build_selector(args: argparse.Namespace) -> TopicSelector:
    """The topic selection of ``ros2 bag record`` arguments (ValueError if none is given)."""
    named = [resolve_topic(t) for t in [*args.topics_positional, *args.topics]]
    all_topics = args.all or args.all_topics
    if not named and not all_topics and not args.regex:
        raise ValueError('no topics to record: give topics (--topics), -a/--all or -e/--regex')
    return TopicSelector(topics=frozenset(named), all_topics=all_topics, regex=args.regex,
                         exclude_regex=args.exclude_regex,
                         exclude_topics=frozenset(resolve_topic(t) for t in args.exclude_topics),
                         include_hidden=args.include_hidden_topics)


def run(args: argparse.Namespace) -> int:
    """Record until SIGINT/SIGTERM; print the summary. Returns the exit code."""
    selector = build_selector(args)
    options = _storage_options(args)
    output = args.output or datetime.now().strftime('rosbag2_%Y_%m_%d-%H_%M_%S')
    bag = BagWriter(output, **options)
    stop = StopFlag()
    previous = {s: signal.signal(s, stop.set) for s in (signal.SIGINT, signal.SIGTERM)}
    error: str | None = None
    try:
        rclpy.init(signal_handler_options=SignalHandlerOptions.NO)
        overrides = [Parameter('use_sim_time', value=True)] if args.use_sim_time else []
        node = Node(args.node_name, parameter_overrides=overrides)
        recorder = Recorder(node, bag, selector, args.max_cache_size, args.flush_interval,
                            args.polling_interval / 1000.0, not args.no_discovery,
                            args.use_sim_time)
        recorder.start()
        period = 1.0
        while not stop.wait(period):
            recorder.report_progress(period)
            if recorder.error is not None:
                break
        recorder.stop()
        recorder.report_progress(period)
        print('\n'.join(recorder.summary()), flush=True)
        error = recorder.error
        with teardown_watchdog():             # the bag is closed by now
            recorder.rx_node.destroy_node()
            node.destroy_node()
            rclpy.try_shutdown()
    finally:
        rclpy.try_shutdown()
        for sig, handler in previous.items():
            signal.signal(sig, handler)
        if not bag.closed:
            bag.close()
    if error is not None:
        print(f'ros2 bag record: error: {error}', file=sys.stderr)
        return 1
    return 0
