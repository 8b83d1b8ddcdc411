"""QoS profiles of the VAA topics, in one place (docs/ARCHITECTURE.md).

* ``SENSOR``: high-rate sensor streams (IMU, magnetometer, mocap): keep last 5,
  best effort, volatile (``qos_profile_sensor_data``). A late sample is
  worthless; a reliable retransmission would only add latency.
* ``CONTROL``: setpoints, commands, estimator state, actuators: keep last 10,
  reliable, volatile.
* ``LATCHED``: state that a late joiner must see (``/gs/fsm/state``): keep last 1,
  reliable, transient local.
"""

from __future__ import annotations

from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy

SENSOR = QoSProfile(
    history=HistoryPolicy.KEEP_LAST, depth=5,
    reliability=ReliabilityPolicy.BEST_EFFORT, durability=DurabilityPolicy.VOLATILE)
CONTROL = QoSProfile(
    history=HistoryPolicy.KEEP_LAST, depth=10,
    reliability=ReliabilityPolicy.RELIABLE, durability=DurabilityPolicy.VOLATILE)
LATCHED = QoSProfile(
    history=HistoryPolicy.KEEP_LAST, depth=1,
    reliability=ReliabilityPolicy.RELIABLE, durability=DurabilityPolicy.TRANSIENT_LOCAL)


def bag_profile(qos: QoSProfile):
    """The rosbag2 metadata form (``vaa_common.bag.QosProfile``) of an rclpy profile."""
    from vaa_common.bag import QosProfile as BagQos

    history = {HistoryPolicy.KEEP_LAST: 'keep_last', HistoryPolicy.KEEP_ALL: 'keep_all'}
    reliability = {ReliabilityPolicy.RELIABLE: 'reliable',
                   ReliabilityPolicy.BEST_EFFORT: 'best_effort'}
    durability = {DurabilityPolicy.VOLATILE: 'volatile',
                  DurabilityPolicy.TRANSIENT_LOCAL: 'transient_local'}
    return BagQos(history=history.get(qos.history, 'system_default'), depth=qos.depth,
                  reliability=reliability.get(qos.reliability, 'reliable'),
                  durability=durability.get(qos.durability, 'volatile'))
