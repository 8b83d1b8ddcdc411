"""Synthetic publisher loads of ``vaa bench bag`` (pure data: topic, type, rate, QoS kind).

``graph``: every stream of the full simulated graph at its rate and QoS
(docs/ARCHITECTURE.md, the node sources): about 2000 messages/s. ``5khz``: one
sensor_msgs/Imu stream at 5 kHz, best effort (the hard case: nothing
retransmits a sample the recorder misses). QoS kinds are those of
``vaa_common.qos``: ``sensor`` (best effort, keep last 5), ``control``
(reliable, keep last 10), ``latched`` (reliable, transient local, keep last 1).
"""

from __future__ import annotations

from typing import NamedTuple


class Stream(NamedTuple):
    """One published stream."""

    topic: str
    type_name: str
    rate: float
    qos: str


PROFILES: dict[str, tuple[Stream, ...]] = {
    'graph': (
        Stream('/uav/imu', 'sensor_msgs/msg/Imu', 200.0, 'sensor'),
        Stream('/sim/truth', 'vaa_msgs/msg/SimTruth', 200.0, 'control'),
        Stream('/sim/truth/odom', 'nav_msgs/msg/Odometry', 200.0, 'control'),
        Stream('/uav/actuators', 'vaa_msgs/msg/ActuatorCommand', 200.0, 'control'),
        Stream('/uav/estimator/state', 'vaa_msgs/msg/EstimatorState', 200.0, 'control'),
        Stream('/uav/estimator/odom', 'nav_msgs/msg/Odometry', 200.0, 'control'),
        Stream('/uav/control/attitude_setpoint', 'vaa_msgs/msg/AttitudeSetpoint', 200.0,
               'control'),
        Stream('/gs/mocap/pose', 'geometry_msgs/msg/PoseStamped', 100.0, 'sensor'),
        Stream('/uav/mag', 'sensor_msgs/msg/MagneticField', 75.0, 'sensor'),
        Stream('/uav/rc', 'vaa_msgs/msg/RcInput', 50.0, 'sensor'),
        Stream('/gs/setpoint', 'vaa_msgs/msg/TrajectorySetpoint', 50.0, 'control'),
        Stream('/uav/setpoint', 'vaa_msgs/msg/TrajectorySetpoint', 40.0, 'control'),
        Stream('/uav/control/status', 'vaa_msgs/msg/ControllerStatus', 50.0, 'control'),
        Stream('/uav/mocap/pose', 'geometry_msgs/msg/PoseStamped', 40.0, 'sensor'),
        Stream('/uav/velocity/measured', 'vaa_msgs/msg/VelocityMeasurement', 40.0, 'control'),
        Stream('/uav/esc', 'vaa_msgs/msg/EscStatus', 20.0, 'sensor'),
        Stream('/gs/link/status', 'vaa_msgs/msg/LinkStatus', 1.0, 'control'),
        Stream('/gs/fsm/state', 'vaa_msgs/msg/FsmState', 1.0, 'latched'),
    ),
    '5khz': (
        Stream('/bench/imu', 'sensor_msgs/msg/Imu', 5000.0, 'sensor'),
    ),
}


def total_rate(profile: str) -> float:
    """Messages per second of a profile."""
    return sum(s.rate for s in PROFILES[profile])
