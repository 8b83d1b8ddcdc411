"""The ``av_estimator`` node: runs :class:`vaa_estimator.av_estimator.AvEstimator` on topics.

Subscribes /uav/imu (sensor_msgs/Imu, FLU), /uav/mag (sensor_msgs/MagneticField,
FLU, T), /uav/esc (vaa_msgs/EscStatus) and /uav/velocity/measured
(vaa_msgs/VelocityMeasurement from mc_quat_pos_control: mocap/GPS velocity,
position and the mocap attitude used for the yaw alignment, eq. 21).
Publishes, once per IMU sample, /uav/estimator/state (vaa_msgs/EstimatorState,
NED/FRD) and, while it has a subscriber, /uav/estimator/odom (nav_msgs/Odometry,
map ENU / base_link FLU);
and every ``telemetry_rate``-th of a second the same state on
/uav/estimator/telemetry, the stream the radio carries to the ground station
(its subscribers then never take the 200 Hz state).
Every gain is a parameter (config/av_estimator.yaml; ranges in
vaa_estimator.params.RANGES). Bad samples are counted by the core, never fatal.
"""

from __future__ import annotations

import dataclasses
import math
from typing import Any

from nav_msgs.msg import Odometry
from rclpy.node import Node
from sensor_msgs.msg import Imu, MagneticField

from vaa_common.frames import flu_to_frd
from vaa_common.qos import CONTROL, SENSOR
from vaa_common.ros_local import CachedCount, LocalPublisher
from vaa_common.ros_node import run_node
from vaa_common.ros_params import declare
from vaa_common.ros_raw import ImuDecoder, MagDecoder
from vaa_estimator.av_estimator import AvEstimator
from vaa_estimator.conversions import EscDecoder, EstimatorEncoder, velocity_input
from vaa_estimator.params import RANGES, EstimatorParameterError, EstimatorParams
from vaa_msgs.msg import EscStatus, EstimatorState, VelocityMeasurement


def _declare(node: Node, name: str, default: Any) -> Any:
    """Declare one EstimatorParams field: its text and range from RANGES, else its name."""
    if name in RANGES:
        low, high, text = RANGES[name]
        return declare(node, name, default, text, low, high)
    return declare(node, name, default, name.replace('_', ' '))


class AvEstimatorNode(Node):
    """Thin wrapper: parameters -> EstimatorParams, messages -> core, core -> messages."""

    def __init__(self, **node_options) -> None:
        """Declare every parameter, build the core, create the topics."""
        super().__init__('av_estimator', **node_options)
        values = {}
        for f in dataclasses.fields(EstimatorParams):
            values[f.name] = _declare(self, f.name, f.default)
            if isinstance(f.default, tuple):
                values[f.name] = tuple(float(v) for v in values[f.name])
        params = EstimatorParams(**values).validate()    # EstimatorParameterError: exit 2
        rate = declare(self, 'telemetry_rate', 20.0, '[Hz] of /uav/estimator/telemetry, the '
                       'state the radio carries (0 = none)', 0.0, 200.0)
        self._telemetry_period = 1.0 / rate if rate > 0.0 else math.inf
        self._telemetry_next = -math.inf
        self.core = AvEstimator(params)
        self.encoder = EstimatorEncoder()
        # in a process group the controller gets the state by a direct call (ros_local)
        self.state_pub = LocalPublisher(self, EstimatorState, '/uav/estimator/state', CONTROL)
        self.odom_pub = self.create_publisher(Odometry, '/uav/estimator/odom', CONTROL)
        self._odom_heard = CachedCount(self.odom_pub)
        self.telemetry_pub = self.create_publisher(EstimatorState, '/uav/estimator/telemetry',
                                                   CONTROL)
        # The sensors come raw and are decoded without rclpy message objects (ros_raw).
        self._decode_imu = ImuDecoder()
        self._decode_mag = MagDecoder()
        self._decode_esc = EscDecoder()
        self.create_subscription(Imu, '/uav/imu', self.imu_callback, SENSOR, raw=True)
        self.create_subscription(MagneticField, '/uav/mag', self.mag_callback, SENSOR, raw=True)
        self.create_subscription(EscStatus, '/uav/esc', self.esc_callback, SENSOR, raw=True)
        self.create_subscription(VelocityMeasurement, '/uav/velocity/measured',
                                 self.velocity_callback, CONTROL)
        self._initialized = False
        self.get_logger().info('av_estimator: waiting for a still vehicle to align '
                               f'({params.init_duration:g} s of IMU)')

    def imu_callback(self, data: bytes) -> None:
        """Advance the filters; publish the state and the odometry for this sample."""
        imu = self._decode_imu(data)
        t, gyro, accel = imu.t, tuple(flu_to_frd(imu.gyro_flu)), tuple(flu_to_frd(imu.accel_flu))
        fine = self.core.fine_alignments
        out = self.core.imu(t, gyro, accel)
        if out.initialized and not self._initialized:
            self._initialized = True
            self.get_logger().info('av_estimator: initialised')
        if self.core.fine_alignments != fine:
            b = out.accel_bias
            self.get_logger().info(
                'av_estimator: aligned on the mocap attitude after '
                f'{self.core.p.init_duration:g} s still on the ground (accelerometer bias '
                f'{b[0]:+.3f} {b[1]:+.3f} {b[2]:+.3f} m/s^2)')
        state = self.encoder.state(out)
        self.state_pub.publish(state)
        if self._odom_heard.get():                     # for tools: encoded only when heard
            self.odom_pub.publish(self.encoder.odom(out))
        if out.t >= self._telemetry_next:
            # next due time from the sample's own stamp: 20 Hz of simulated (or real) time
            late = out.t - self._telemetry_next > self._telemetry_period
            self._telemetry_next = (out.t if late else self._telemetry_next
                                    ) + self._telemetry_period
            self.telemetry_pub.publish(state)

    def mag_callback(self, data: bytes) -> None:
        """Store the magnetometer sample."""
        mag = self._decode_mag(data)
        if not self.core.mag(mag.t, tuple(flu_to_frd(mag.field_flu))):
            self.get_logger().warning('rejected a non-finite magnetometer sample',
                                      throttle_duration_sec=2.0)

    def esc_callback(self, data: bytes) -> None:
        """Store the ESC currents (magnetometer compensation, ground detection)."""
        self.core.esc(*self._decode_esc(data))

    def velocity_callback(self, msg: VelocityMeasurement) -> None:
        """Store the inertial velocity measurement."""
        realigned = self.core.yaw_realignments
        if not self.core.velocity(velocity_input(msg)):
            self.get_logger().warning('rejected an implausible velocity measurement',
                                      throttle_duration_sec=2.0)
        elif self.core.yaw_realignments != realigned:
            self.get_logger().info(
                'av_estimator: heading set from the first mocap attitude (on the ground): '
                f'turned {math.degrees(self.core.last_yaw_realignment):+.1f} deg from the '
                'magnetometer start-up heading')


NODE_CLASS = AvEstimatorNode  # the class a process group (vaa_launch.ros_container) builds


def main(args=None) -> None:
    """Run the node until SIGINT; exit code 2 on bad parameters."""
    run_node(AvEstimatorNode, 'av_estimator', args, config_errors=(EstimatorParameterError,))


if __name__ == '__main__':
    main()
