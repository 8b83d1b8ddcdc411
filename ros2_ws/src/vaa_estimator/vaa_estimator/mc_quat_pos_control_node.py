"""mc_quat_pos_control node: the estimator's velocity measurement from mocap or GPS.

Subscribes ``/uav/mocap/pose`` (geometry_msgs/PoseStamped, map ENU /
base_link FLU, SENSOR QoS) and, with ``use_gps``, ``/uav/gps/velocity``
(geometry_msgs/TwistStamped, map ENU, SENSOR QoS). Publishes
``/uav/velocity/measured`` (vaa_msgs/VelocityMeasurement, NED, CONTROL QoS)
once per accepted mocap sample and once per plausible GPS velocity, stamped
with the stamp of the message it came from (the measurement time).

The mocap velocity is :mod:`vaa_estimator.mocap_velocity` (differencing on
the stamps, 0.5/0.5 low-pass, outlier and gap rules); the first sample and
the first after a gap carry position and attitude but ``world_valid`` False.
GPS velocities pass through after a finite and ``max_speed`` check. Rejected
samples are counted in ``rejected_samples`` (per source) and logged at most
once a second; parameters are read once at start (read-only).
"""

from __future__ import annotations

import math

from geometry_msgs.msg import PoseStamped, TwistStamped
from rclpy.node import Node

from vaa_common.qos import CONTROL, SENSOR
from vaa_common.ros_node import run_node
from vaa_common.ros_params import declare
from vaa_estimator.conversions import (
    gps_measurement,
    mocap_measurement,
    pose_to_ned,
    twist_to_v_ned,
)
from vaa_estimator.mocap_velocity import (
    MocapVelocity,
    MocapVelocityError,
    MocapVelocityParams,
    SampleStatus,
    plausible_velocity,
)
from vaa_msgs.msg import VelocityMeasurement

LOG_PERIOD_S = 1.0

_DEFAULTS = MocapVelocityParams()
#: parameter (the MocapVelocityParams field), default, description, range.
FLOAT_PARAMETERS = (
    ('lowpass_alpha', _DEFAULTS.lowpass_alpha,
     'Low-pass weight of the new differenced velocity [-], (0, 1]; 0.5 = the authors.',
     0.01, 1.0),
    ('max_speed', _DEFAULTS.max_speed,
     'Differenced or GPS speed above which a sample is an outlier [m/s].', 0.1, 100.0),
    ('max_jump', _DEFAULTS.max_jump,
     'Largest distance from the constant-velocity predicted position [m].', 0.01, 100.0),
    ('max_gap', _DEFAULTS.max_gap,
     'Longest interval between accepted samples still differenced [s].', 0.01, 10.0),
    ('min_dt', _DEFAULTS.min_dt,
     'Closer (or equal, backwards) stamps are rejected [s]; < max_gap.', 0.0, 1.0),
    ('position_noise_std', _DEFAULTS.position_noise_std,
     'Mocap position noise per axis [m], sets velocity_std.', 0.0, 1.0),
)


class McQuatPosControlNode(Node):
    """Publishes the velocity measurement of the mocap and GPS streams."""

    def __init__(self, **node_options) -> None:
        """Declare the parameters, build the core, create the topics."""
        super().__init__('mc_quat_pos_control', **node_options)
        params, use_gps, self.gps_std = self.declare_node_parameters()
        self.mocap = MocapVelocity(params)
        self.max_speed = params.max_speed
        self.last_t: float | None = None
        self.gps_rejected = 0
        self.pub = self.create_publisher(VelocityMeasurement, '/uav/velocity/measured', CONTROL)
        self.create_subscription(PoseStamped, '/uav/mocap/pose', self.pose_callback, SENSOR)
        if use_gps:
            self.create_subscription(TwistStamped, '/uav/gps/velocity', self.gps_callback,
                                     SENSOR)
        self.get_logger().info(
            f'mocap velocity: alpha {params.lowpass_alpha:g}, max speed {params.max_speed:g} '
            f'm/s, max jump {params.max_jump:g} m, max gap {params.max_gap:g} s, '
            f'gps {"on" if use_gps else "off"}')

    def declare_node_parameters(self) -> tuple[MocapVelocityParams, bool, float]:
        """Declare the parameters (read-only, units, ranges); return the core's and the GPS's."""
        values = {}
        for name, default, description, low, high in FLOAT_PARAMETERS:
            values[name] = declare(self, name, default, description, low, high)
        use_gps = declare(self, 'use_gps', False, 'Also publish /uav/gps/velocity (TwistStamped, '
                          'map ENU) as SOURCE_GPS.')
        gps_std = declare(self, 'gps_velocity_std', 0.05, 'GPS velocity noise per axis [m/s], '
                          'published as velocity_std.', 0.0, 10.0)
        return MocapVelocityParams(**values), bool(use_gps), float(gps_std)

    def pose_callback(self, msg: PoseStamped) -> None:
        """Difference one mocap pose; publish it when accepted."""
        t, position_ned, q_ned_frd = pose_to_ned(msg)
        out = self.mocap.update(t, position_ned, q_ned_frd)
        if not out.accepted:
            self.get_logger().warning(
                f'mocap sample at {t:.3f} s rejected ({out.status.value}); '
                f'{out.rejected} rejected so far', throttle_duration_sec=LOG_PERIOD_S)
            return
        if out.status is SampleStatus.START:
            self.get_logger().info(f'first mocap sample at {t:.3f} s')
        elif out.status in (SampleStatus.GAP, SampleStatus.CLOCK_RESET):
            self.get_logger().warning(
                f'mocap {out.status.value} ({t - self.last_t:+.3f} s since the last accepted '
                f'sample): differencing restarts', throttle_duration_sec=LOG_PERIOD_S)
        self.last_t = t
        self.pub.publish(mocap_measurement(out, msg.header.stamp))

    def gps_callback(self, msg: TwistStamped) -> None:
        """Pass one GPS velocity through if it is finite and plausible."""
        t, v_ned = twist_to_v_ned(msg)
        if not (math.isfinite(t) and plausible_velocity(v_ned, self.max_speed)):
            self.gps_rejected += 1
            self.get_logger().warning(
                f'GPS velocity at {t:.3f} s rejected (not finite or faster than '
                f'{self.max_speed:g} m/s); {self.gps_rejected} rejected so far',
                throttle_duration_sec=LOG_PERIOD_S)
            return
        self.pub.publish(gps_measurement(v_ned, msg.header.stamp, self.gps_std,
                                         self.gps_rejected))


NODE_CLASS = McQuatPosControlNode  # the class a process group (vaa_launch.ros_container) builds


def main(args=None) -> None:
    """Run the node until SIGINT; exit code 2 on bad parameters."""
    run_node(McQuatPosControlNode, 'mc_quat_pos_control', args,
             config_errors=(MocapVelocityError,))


if __name__ == '__main__':
    main()
