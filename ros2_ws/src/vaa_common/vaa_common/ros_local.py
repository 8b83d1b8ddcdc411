"""Direct delivery between the nodes of one process group (the in-process shortcut of a container).

Every DDS hop between two Python nodes costs about 140 us of CPU even inside one
process (publisher write, reader history, listener, executor dispatch; measured
with a 500 Hz raw ``std_msgs/Int32`` between two nodes on one EventsExecutor),
and the flight loop makes two such hops per 200 Hz control period after the
IMU: estimator -> controller (``/uav/estimator/state``) and controller ->
simulator (``/uav/actuators``). In a process group (:mod:`vaa_launch.ros_container`)
a topic that one node of the group publishes with a :class:`LocalPublisher`
and another subscribes with :func:`create_local_subscription` is delivered by
calling the subscriber's callback with the serialized message, in the
publisher's thread, before ``publish`` returns (as rclcpp's intra-process
delivery does for components). The message still goes out on DDS, but only
while somebody outside the group subscribes (a recorder, ``ros2 topic echo``):
the DDS publisher always exists, so the topic is discovered and recorded as
before.

What changes for an in-group subscriber: it hears only the group's publisher
of that topic (a publisher in another process is not heard; there is no DDS
subscription to hear it with), and ``ros2 topic info`` does not list it. A
subscriber whose topic has no publisher in the group gets an ordinary DDS
subscription, so a node run alone, or moved out of the group with
``--own-process``, behaves as before.

Rules: only serialized messages (bytes) are published and delivered (the
200 Hz paths are encoded with ``vaa_common.ros_cdr`` anyway); publish only
from the executor's thread, so that the subscriber's callback runs where the
executor would have run it; a callback that raises propagates to the
publisher (the container names the innermost node of the traceback).
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable
from typing import Any

#: [s] of wall time between two asks for a DDS publisher's subscriber count
RECHECK_S = 0.5

_group: _Group | None = None


class CachedCount:
    """A publisher's DDS subscription count, asked at most every ``RECHECK_S``.

    ``Publisher.get_subscription_count`` is a call into rcl (about 20 us); a
    200 Hz stream that is published only while heard asks through this.
    """

    def __init__(self, publisher: Any) -> None:
        """Count the subscriptions of ``publisher`` (an rclpy Publisher)."""
        self._publisher = publisher
        self._count = 0
        self._asked = -math.inf

    def get(self) -> int:
        """The count, at most ``RECHECK_S`` old."""
        now = time.monotonic()
        if now - self._asked >= RECHECK_S:
            self._count = self._publisher.get_subscription_count()
            self._asked = now
        return self._count


class LocalPublisher:
    """A DDS publisher that also calls the group's subscribers of its topic directly."""

    def __init__(self, node: Any, msg_type: Any, topic: str, qos: Any) -> None:
        """Create the DDS publisher; register with the process group, if there is one."""
        self.dds = node.create_publisher(msg_type, topic, qos)
        self.msg_type = msg_type
        self.topic = self.dds.topic_name
        self.local: list[Callable[[bytes], None]] = []
        self._outside = CachedCount(self.dds)
        if _group is not None:
            _group.publishers.setdefault(self.topic, []).append(self)

    def publish(self, data: bytes) -> None:
        """Hand ``data`` (a serialized message) to the group's subscribers, then to DDS."""
        if not isinstance(data, bytes):
            raise TypeError(f'{self.topic}: LocalPublisher publishes serialized messages '
                            f'(bytes), got {type(data).__name__}')
        for callback in self.local:
            callback(data)
        if self._outside.get():
            self.dds.publish(data)


class _Pending:
    """A subscription waiting for the group to be complete."""

    def __init__(self, node: Any, msg_type: Any, topic: str,
                 callback: Callable[[bytes], None], qos: Any) -> None:
        self.node, self.msg_type, self.topic = node, msg_type, topic
        self.callback, self.qos = callback, qos
        self.local_from: LocalPublisher | None = None

    def resolve(self, publishers: dict[str, list[LocalPublisher]]) -> None:
        """Attach to the group's publisher of the topic, or else subscribe on DDS."""
        for pub in publishers.get(self.node.resolve_topic_name(self.topic), []):
            if pub.msg_type is self.msg_type:
                pub.local.append(self.callback)
                self.local_from = pub
                return
        self.node.create_subscription(self.msg_type, self.topic, self.callback, self.qos,
                                      raw=True)


class _Group:
    def __init__(self) -> None:
        self.publishers: dict[str, list[LocalPublisher]] = {}
        self.pending: list[_Pending] = []


def create_local_subscription(node: Any, msg_type: Any, topic: str,
                              callback: Callable[[bytes], None], qos: Any) -> None:
    """Subscribe ``callback`` to the serialized messages of ``topic``.

    Outside a process group: an ordinary raw DDS subscription, created now.
    Inside one: decided by :func:`end_group` once every node of the group is
    built (a direct delivery from the group's LocalPublisher of the topic, or
    else a raw DDS subscription).
    """
    pending = _Pending(node, msg_type, topic, callback, qos)
    if _group is None:
        pending.resolve({})
    else:
        _group.pending.append(pending)


def begin_group() -> None:
    """The nodes built from now on form one process group (the container calls this)."""
    global _group
    _group = _Group()


def end_group() -> list[tuple[str, str]]:
    """Connect the group's subscriptions; returns (subscribing node, topic) of the direct ones."""
    global _group
    group, _group = _group, None
    if group is None:
        return []
    direct = []
    for pending in group.pending:
        pending.resolve(group.publishers)
        if pending.local_from is not None:
            direct.append((pending.node.get_name(), pending.local_from.topic))
    return direct
