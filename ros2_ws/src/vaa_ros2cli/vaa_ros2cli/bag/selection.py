"""Pure rules of the recorder and player: which topics, which QoS, how to remap, loss counting.

Kept apart from the rclpy modules so they are unit-tested without ROS.
QoS values are the rosbag2 metadata strings (``reliable``, ``best_effort``,
``transient_local``, ``volatile``, ``keep_last``...).
"""

from __future__ import annotations

import re
from collections.abc import Iterable, Mapping, Sequence
from dataclasses import dataclass
from typing import Any

#: Subscription depth of the recorder (keep last): deep, so a slow take never overwrites.
RECORD_DEPTH = 5000
#: Publisher depth of the player when the recorded profiles do not say (rmw reports 0).
PLAY_DEFAULT_DEPTH = 10


def resolve_topic(name: str) -> str:
    """Make a topic name absolute as a node in ``/`` does (``chatter`` -> ``/chatter``).

    Args:
        name: A topic name, absolute or relative (``~`` is not supported).

    Returns:
        The absolute name.

    Raises:
        ValueError: If the name is empty or uses ``~``.
    """
    name = name.strip()
    if not name or name.startswith('~'):
        raise ValueError(f'invalid topic name {name!r}')
    return name if name.startswith('/') else '/' + name


def is_hidden(name: str) -> bool:
    """Whether any component of a topic name starts with ``_`` (hidden in ROS 2)."""
    return any(part.startswith('_') for part in name.split('/') if part)


@dataclass
class TopicSelector:
    """Which discovered topics a recording (or playback) takes, as rosbag2 decides.

    Attributes:
        topics: Explicitly named topics (absolute).
        all_topics: ``-a`` / ``--all-topics``.
        regex: ``-e`` (``re.search``, as rosbag2's ``std::regex_search``); '' = none.
        exclude_regex: ``-x`` / ``--exclude-regex``; '' = none.
        exclude_topics: ``--exclude-topics``.
        include_hidden: ``--include-hidden-topics`` (hidden topics are always taken when
            named explicitly).
    """

    topics: frozenset[str] = frozenset()
    all_topics: bool = False
    regex: str = ''
    exclude_regex: str = ''
    exclude_topics: frozenset[str] = frozenset()
    include_hidden: bool = False

    def __post_init__(self) -> None:
        """Compile the expressions; raise ValueError naming a bad one."""
        try:
            self._regex = re.compile(self.regex) if self.regex else None
        except re.error as exc:
            raise ValueError(f'invalid --regex {self.regex!r}: {exc}') from None
        try:
            self._exclude = re.compile(self.exclude_regex) if self.exclude_regex else None
        except re.error as exc:
            raise ValueError(f'invalid --exclude-regex {self.exclude_regex!r}: {exc}') from None

    @property
    def explicit_only(self) -> bool:
        """Whether only named topics are taken (discovery can stop once all are found)."""
        return not self.all_topics and self._regex is None

    def wants(self, name: str) -> bool:
        """Whether topic ``name`` is selected."""
        if name in self.exclude_topics or (self._exclude and self._exclude.search(name)):
            return False
        if name in self.topics:
            return True
        if is_hidden(name) and not self.include_hidden:
            return False
        if self.all_topics:
            return True
        return bool(self._regex and self._regex.search(name))


def subscription_qos(offered: Sequence[Mapping[str, Any]]) -> dict[str, Any]:
    """The recorder's subscription QoS, compatible with every offered profile.

    Best effort if any publisher is best effort (a reliable reader would not
    match it), transient local only if all publishers are (so late-joining
    history is fetched without refusing volatile publishers); keep last
    :data:`RECORD_DEPTH`.

    Args:
        offered: The publishers' offered profiles (``to_dict`` form).

    Returns:
        ``{'reliability', 'durability', 'history', 'depth'}``.
    """
    reliable = bool(offered) and all(p.get('reliability') != 'best_effort' for p in offered)
    latched = bool(offered) and all(p.get('durability') == 'transient_local' for p in offered)
    return {'reliability': 'reliable' if reliable else 'best_effort',
            'durability': 'transient_local' if latched else 'volatile',
            'history': 'keep_last', 'depth': RECORD_DEPTH}


def playback_qos(recorded: Sequence[Mapping[str, Any]]) -> dict[str, Any]:
    """The player's publisher QoS from the recorded offered profiles (rosbag2's adaptation).

    Reliable only if all recorded publishers were, transient local only if
    all were; keep last with the largest recorded depth (or
    :data:`PLAY_DEFAULT_DEPTH` when none is known).

    Args:
        recorded: ``offered_qos_profiles`` of the topic in metadata.yaml (may be empty).

    Returns:
        ``{'reliability', 'durability', 'history', 'depth'}``.
    """
    if not recorded:
        return {'reliability': 'reliable', 'durability': 'volatile', 'history': 'keep_last',
                'depth': PLAY_DEFAULT_DEPTH}
    reliable = all(p.get('reliability') == 'reliable' for p in recorded)
    latched = all(p.get('durability') == 'transient_local' for p in recorded)
    depths = [int(p.get('depth') or 0) for p in recorded
              if p.get('history') in ('keep_last', None)]
    depth = max(depths, default=0) or PLAY_DEFAULT_DEPTH
    return {'reliability': 'reliable' if reliable else 'best_effort',
            'durability': 'transient_local' if latched else 'volatile',
            'history': 'keep_last', 'depth': depth}


def parse_remaps(rules: Iterable[str]) -> dict[str, str]:
    """Parse ``--remap from:=to`` rules into a topic map.

    Args:
        rules: Strings ``from:=to`` (names resolved like :func:`resolve_topic`).

    Returns:
        ``{from: to}``.

    Raises:
        ValueError: If a rule is not ``from:=to``.
    """
    mapping: dict[str, str] = {}
    for rule in rules:
        source, sep, target = rule.partition(':=')
        if not sep or not source or not target:
            raise ValueError(f'invalid remap rule {rule!r}: expected from:=to')
        mapping[resolve_topic(source)] = resolve_topic(target)
    return mapping


def parse_custom_data(items: Iterable[str]) -> dict[str, str]:
    """Parse ``--custom-data KEY=VALUE`` items.

    Raises:
        ValueError: If an item has no ``=`` or an empty key.
    """
    data: dict[str, str] = {}
    for item in items:
        key, sep, value = item.partition('=')
        if not sep or not key:
            raise ValueError(f'invalid --custom-data {item!r}: expected KEY=VALUE')
        data[key] = value
    return data


@dataclass
class TopicCounts:
    """What the recorder saw on one topic.

    Attributes:
        received: Messages taken from the subscription.
        written: Messages written to the bag.
        queue_dropped: Dropped because the write queue was over ``--max-cache-size``.
        rmw_lost: Reported lost by the middleware (message-lost QoS event).
        sequence_gaps: Missing publication sequence numbers of a single publisher.
        write_failed: Received but not written because the bag could not be written.
    """

    received: int = 0
    written: int = 0
    queue_dropped: int = 0
    rmw_lost: int = 0
    sequence_gaps: int = 0
    write_failed: int = 0

    @property
    def lost(self) -> int:
        """Messages known lost.

        Queue drops plus write failures plus the larger of the two transport
        counts (both may report the same sample).
        """
        return (self.queue_dropped + self.write_failed
                + max(self.rmw_lost, self.sequence_gaps))


#: [s] a topic's publisher count must stay at one before sequence numbers are compared again
SETTLE_S = 0.5


class SequenceTracker:
    """Counts gaps in one publisher's publication sequence numbers.

    Only meaningful while the topic has one publisher: several interleave
    their own numbers, and the middleware's message info does not say whose
    a message is. So comparing stops the moment the matched publisher count
    changes, and starts again (from a new baseline) only when the count has
    stayed at one for ``SETTLE_S``: a publisher that left may still have
    messages queued in the reader. A number lower than the last means the
    publisher restarted: a new baseline, no gap.
    """

    def __init__(self) -> None:
        """Start with no baseline."""
        self.last: int | None = None
        self.enabled = True
        self.publishers: int | None = None
        self._enable_at: float | None = None

    def start(self, publishers: int) -> None:
        """The count when the topic was subscribed: compare at once if it is one."""
        self.publishers = publishers
        self.last = None
        self.enabled = publishers == 1
        self._enable_at = None

    def publishers_now(self, count: int, now: float) -> None:
        """The matched publisher count at ``now`` [s, monotonic], before taking messages."""
        if count != self.publishers:
            self.publishers = count
            self.last = None
            self.enabled = False
            self._enable_at = now + SETTLE_S if count == 1 else None
        elif self._enable_at is not None and now >= self._enable_at:
            self._enable_at = None
            self.last = None
            self.enabled = True

    def observe(self, sequence: int | None) -> int:
        """Take the next received number; return how many numbers were skipped before it."""
        if not self.enabled or not sequence:
            return 0
        last, self.last = self.last, sequence
        if last is None or sequence <= last:
            return 0
        return sequence - last - 1
