"""The rosbag2 metadata form of an rclpy QoS profile (what ``offered_qos_profiles`` stores)."""

from __future__ import annotations

from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy

from vaa_bag.profiles import QosProfile


def bag_profile(qos: QoSProfile) -> QosProfile:
    """The rosbag2 metadata form (:class:`vaa_bag.QosProfile`) of an rclpy profile."""
    history = {HistoryPolicy.KEEP_LAST: 'keep_last', HistoryPolicy.KEEP_ALL: 'keep_all'}
    reliability = {ReliabilityPolicy.RELIABLE: 'reliable',
                   ReliabilityPolicy.BEST_EFFORT: 'best_effort'}
    durability = {DurabilityPolicy.VOLATILE: 'volatile',
                  DurabilityPolicy.TRANSIENT_LOCAL: 'transient_local'}
    return QosProfile(history=history.get(qos.history, 'system_default'), depth=qos.depth,
                  reliability=reliability.get(qos.reliability, 'reliable'),
                  durability=durability.get(qos.durability, 'volatile'))
