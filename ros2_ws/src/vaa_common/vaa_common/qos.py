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

