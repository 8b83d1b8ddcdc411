"""mc_quat_pos_control node: the estimator's velocity measurement from mocap or GPS.

Subscribes ``/uav/mocap/pose`` (geometry_msgs/PoseStamped, map ENU /
base_link FLU, SENSOR QoS) unless ``use_mocap`` is false (outdoors: no
Vicon, docs/LAUNCH.md) and, with ``use_gps``, ``/uav/gps/velocity``
(geometry_msgs/TwistStamped, map ENU) and ``/uav/gps/fix``
(sensor_msgs/NavSatFix), SENSOR QoS. Publishes ``/uav/velocity/measured``
(vaa_msgs/VelocityMeasurement, NED, CONTROL QoS) once per accepted mocap
sample and once per accepted GPS velocity, stamped with the measurement time
(the stamp of the message it came from, less ``gps_delay`` for the GPS).

The mocap velocity is :mod:`vaa_estimator.mocap_velocity` (differencing on
the stamps, 0.5/0.5 low-pass, outlier and gap rules); the first sample and
the first after a gap carry position and attitude but ``world_valid`` False.
GPS velocities are :mod:`vaa_estimator.gps_velocity` (finite, ``max_speed``
and jump checks); the latest fix no older than a second goes with them as
metres north, east, down of ``gps_origin`` (the first fix when it is NaN),
moved on to the velocity's instant by the core. Rejected samples are
counted in ``rejected_samples`` (per source) and logged at most once a second;
parameters are read once at start (read-only).
"""

from __future__ import annotations

import math

from builtin_interfaces.msg import Time
from geometry_msgs.msg import PoseStamped, TwistStamped
from rclpy.node import Node
from sensor_msgs.msg import NavSatFix

from vaa_common.conversions import np_to_vector3
from vaa_common.qos import CONTROL, SENSOR
from vaa_common.ros_cdr import stamp_parts
from vaa_common.ros_node import run_node
from vaa_common.ros_params import declare
from vaa_estimator.conversions import (
    gps_measurement,
    mocap_measurement,
    pose_to_ned,
    stamp_to_seconds,
    twist_to_v_ned,
)
from vaa_estimator.gps_velocity import GpsFix, GpsVelocity, GpsVelocityParams
from vaa_estimator.mocap_velocity import (
    MocapVelocity,
    MocapVelocityError,
    MocapVelocityParams,
    SampleStatus,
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
        params, use_mocap, use_gps = self.declare_node_parameters()
        self.mocap = MocapVelocity(params)
        self.last_t: float | None = None
        self.gps = GpsVelocity(GpsVelocityParams(delay_s=self.gps_delay,
                                                 max_speed=params.max_speed))
        if all(math.isfinite(v) for v in self.gps_origin):
            self.gps.origin = GpsFix(0.0, *self.gps_origin, valid=True)
        self.pub = self.create_publisher(VelocityMeasurement, '/uav/velocity/measured', CONTROL)
        if use_mocap:
            self.create_subscription(PoseStamped, '/uav/mocap/pose', self.pose_callback, SENSOR)
        if use_gps:
            self.create_subscription(TwistStamped, '/uav/gps/velocity', self.gps_callback,
                                     SENSOR)
            self.create_subscription(NavSatFix, '/uav/gps/fix', self.fix_callback, SENSOR)
        self.get_logger().info(
            f'mocap {"on" if use_mocap else "off"}: alpha {params.lowpass_alpha:g}, max speed '
            f'{params.max_speed:g} m/s, max jump {params.max_jump:g} m, max gap '
            f'{params.max_gap:g} s; gps {"on" if use_gps else "off"}')

    def declare_node_parameters(self) -> tuple[MocapVelocityParams, bool, bool]:
        """Declare the parameters (read-only, units, ranges); the core's, use_mocap, use_gps."""
        values = {}
        for name, default, description, low, high in FLOAT_PARAMETERS:
            values[name] = declare(self, name, default, description, low, high)
        use_mocap = declare(self, 'use_mocap', True, 'Subscribe /uav/mocap/pose (false: no '
                            'Vicon, outdoors).')
        use_gps = declare(self, 'use_gps', False, 'Also publish /uav/gps/velocity (TwistStamped, '
                          'map ENU) with /uav/gps/fix (NavSatFix) as SOURCE_GPS.')
        self.gps_std = float(declare(self, 'gps_velocity_std', 0.05, 'GPS velocity noise per '
                                     'axis [m/s], published as velocity_std.', 0.0, 10.0))
        self.gps_delay = float(declare(self, 'gps_delay', 0.0, 'GPS latency not in its stamps '
                                       '[s]: 0 when they are measurement times.', 0.0, 2.0))
        self.gps_origin = tuple(float(v) for v in declare(
            self, 'gps_origin', (math.nan,) * 3, 'Local NED origin: latitude [deg], longitude '
            '[deg], height [m]; NaN: the first fix.'))
        return MocapVelocityParams(**values), bool(use_mocap), bool(use_gps)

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

    def fix_callback(self, msg: NavSatFix) -> None:
        """Keep the latest GPS fix (the first valid one is the origin unless ``gps_origin``)."""
        self.gps.add_fix(GpsFix(stamp_to_seconds(msg.header.stamp), msg.latitude,
                                msg.longitude, msg.altitude,
                                valid=msg.status.status >= msg.status.STATUS_FIX))

    def gps_callback(self, msg: TwistStamped) -> None:
        """One GPS velocity: checked, with the latest fix's position at its stamp, published."""
        t, v_ned = twist_to_v_ned(msg)
        res = self.gps.update(t, tuple(float(v) for v in v_ned))
        if not res.accepted:
            self.get_logger().warning(
                f'GPS velocity at {t:.3f} s rejected ({res.reason}); {self.gps.rejected} '
                'rejected so far', throttle_duration_sec=LOG_PERIOD_S)
            return
        meas = res.measurement
        stamp = msg.header.stamp        # the measurement time, unless the latency is not in it
        if self.gps_delay > 0.0:
            sec, nanosec = stamp_parts(meas.t)
            stamp = Time(sec=sec, nanosec=nanosec)
        out = gps_measurement(v_ned, stamp, self.gps_std, self.gps.rejected)
        if meas.position_ned is not None:      # the fix, at the velocity's instant (the core)
            out.position_world = np_to_vector3(meas.position_ned)
            out.position_valid = True
        self.pub.publish(out)


NODE_CLASS = McQuatPosControlNode  # the class a process group (vaa_launch.ros_container) builds


def main(args=None) -> None:
    """Run the node until SIGINT; exit code 2 on bad parameters."""
    run_node(McQuatPosControlNode, 'mc_quat_pos_control', args,
             config_errors=(MocapVelocityError,))


if __name__ == '__main__':
    main()
