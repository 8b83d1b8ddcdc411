"""Offered QoS profiles as rosbag2 (metadata version 9, Jazzy) records them.

Pure data: no rclpy. Enum values are the lower-case strings rosbag2 v9 writes
(``keep_last``, ``best_effort``, ...); durations are integer nanoseconds, and
:data:`INFINITE_NS` (``2**63 - 1`` ns, i.e. ``{sec: 9223372036, nsec: 854775807}``)
means "infinite", as rmw does.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

from vaa_bag.errors import BagError

#: rmw's "infinite" duration [ns]: written as ``{sec: 9223372036, nsec: 854775807}``.
INFINITE_NS = 2**63 - 1

_NS_PER_S = 1_000_000_000

_CHOICES: dict[str, frozenset[str]] = {
    'history': frozenset({'system_default', 'keep_last', 'keep_all', 'unknown'}),
    'reliability': frozenset({'system_default', 'reliable', 'best_effort', 'unknown'}),
    'durability': frozenset({'system_default', 'transient_local', 'volatile', 'unknown'}),
    'liveliness': frozenset({'system_default', 'automatic', 'manual_by_topic', 'unknown'}),
}


def _duration(ns: int) -> dict[str, int]:
    """Split a non-negative duration [ns] into rosbag2's ``{sec, nsec}`` mapping."""
    sec, nsec = divmod(ns, _NS_PER_S)
    return {'sec': sec, 'nsec': nsec}


@dataclass(frozen=True)
class QosProfile:
    """One offered QoS profile of a recorded topic.

    Attributes:
        reliability: ``reliable`` or ``best_effort`` (or ``system_default``/``unknown``).
        durability: ``volatile`` or ``transient_local`` (or ``system_default``/``unknown``).
        history: ``keep_last`` or ``keep_all`` (or ``system_default``/``unknown``).
        depth: Queue depth [messages], used with ``keep_last``.
        deadline_ns: Deadline [ns]; :data:`INFINITE_NS` = none.
        lifespan_ns: Lifespan [ns]; :data:`INFINITE_NS` = none.
        liveliness: ``automatic`` or ``manual_by_topic`` (or ``system_default``/``unknown``).
        liveliness_lease_duration_ns: Liveliness lease duration [ns]; :data:`INFINITE_NS` = none.
        avoid_ros_namespace_conventions: The rmw flag of that name.

    Raises:
        BagError: On construction, if a value is not one rosbag2 can record.
    """

    reliability: str = 'reliable'
    durability: str = 'volatile'
    history: str = 'keep_last'
    depth: int = 10
    deadline_ns: int = INFINITE_NS
    lifespan_ns: int = INFINITE_NS
    liveliness: str = 'automatic'
    liveliness_lease_duration_ns: int = INFINITE_NS
    avoid_ros_namespace_conventions: bool = False

    def __post_init__(self) -> None:
        """Validate every field (see the class docstring)."""
        for field, allowed in _CHOICES.items():
            value = getattr(self, field)
            if value not in allowed:
                raise BagError(
                    f'QoS {field} {value!r} is not one of {", ".join(sorted(allowed))}')
        for field in ('depth', 'deadline_ns', 'lifespan_ns', 'liveliness_lease_duration_ns'):
            value = getattr(self, field)
            if isinstance(value, bool) or not isinstance(value, int) or not (
                    0 <= value <= INFINITE_NS):
                raise BagError(f'QoS {field} must be an integer in [0, 2**63 - 1], got {value!r}')
        if not isinstance(self.avoid_ros_namespace_conventions, bool):
            raise BagError('QoS avoid_ros_namespace_conventions must be a bool')

    def to_dict(self) -> dict[str, Any]:
        """Return the profile as one entry of the v9 ``offered_qos_profiles`` list.

        Returns:
            A mapping in rosbag2's key order; durations as ``{sec, nsec}``.
        """
        return {
            'history': self.history,
            'depth': self.depth,
            'reliability': self.reliability,
            'durability': self.durability,
            'deadline': _duration(self.deadline_ns),
            'lifespan': _duration(self.lifespan_ns),
            'liveliness': self.liveliness,
            'liveliness_lease_duration': _duration(self.liveliness_lease_duration_ns),
            'avoid_ros_namespace_conventions': self.avoid_ros_namespace_conventions,
        }
