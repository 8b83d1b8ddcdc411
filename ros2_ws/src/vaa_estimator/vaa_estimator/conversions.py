"""ROS messages <-> core values of the estimator package: both nodes and ``vaa replay``.

Incoming standard messages are REP 103 (``map`` ENU, ``base_link`` FLU) and
go through :mod:`vaa_common.frames`, the one module that converts frames;
the ``vaa_msgs`` messages are NED/FRD.

* ``mc_quat_pos_control``: mocap poses and GPS velocities in, message
  objects of ``vaa_msgs/VelocityMeasurement`` out. Stamps are copied as
  ``builtin_interfaces/Time``, so a published measurement carries exactly
  the stamp of the pose it came from.
* ``av_estimator`` (and ``vaa replay``): the ESC status decoded from CDR,
  the velocity measurement from its message object; the outputs serialized
  straight to CDR with ``vaa_common.ros_cdr`` (no message objects: 200 Hz in
  the node, tens of thousands of messages in a replay). The Odometry is map
  ENU / base_link FLU with the twist in the body frame (nav_msgs
  convention): ``linear`` = the ground velocity in FLU.
"""

from __future__ import annotations

import numpy as np
from builtin_interfaces.msg import Time
from geometry_msgs.msg import PoseStamped, TwistStamped

from vaa_common import so3
from vaa_common.conversions import np_to_quaternion, np_to_vector3, quaternion_to_np
from vaa_common.frames import (
    FloatArray,
    FrameError,
    enu_to_ned,
    frd_to_flu,
    ned_to_enu,
    q_enu_flu_to_q_ned_frd,
    q_ned_frd_to_q_enu_flu,
)
from vaa_common.ros_cdr import CdrPacker, CdrUnpacker, indices, stamp_parts
from vaa_estimator.av_estimator import EstimatorOutput, VelocityInput
from vaa_estimator.gps_velocity import GpsVelocityParams
from vaa_estimator.mocap_velocity import VelocityOutput
from vaa_msgs.msg import VelocityMeasurement

#: ``header.frame_id`` of every published measurement.
FRAME_ID = 'ned'


def stamp_to_seconds(stamp: Time) -> float:
    """A ``builtin_interfaces/Time`` as float seconds."""
    return stamp.sec + stamp.nanosec * 1e-9


def pose_to_ned(msg: PoseStamped) -> tuple[float, FloatArray, FloatArray]:
    """Read a mocap pose (map ENU / base_link FLU).

    Args:
        msg: The pose; ``header.stamp`` is its capture time.

    Returns:
        ``(t, position_ned, q_ned_frd)``: the stamp (s), the NED position (m)
        and the FRD->NED attitude ``(w, x, y, z)``. A quaternion that cannot
        be converted (NaN, Inf, zero) comes back as NaN, for the core to
        reject and count.
    """
    p = msg.pose.position
    position_ned = enu_to_ned((p.x, p.y, p.z))
    try:
        q_ned_frd = q_enu_flu_to_q_ned_frd(quaternion_to_np(msg.pose.orientation))
    except FrameError:
        q_ned_frd = np.full(4, np.nan)
    return stamp_to_seconds(msg.header.stamp), position_ned, q_ned_frd


def twist_to_v_ned(msg: TwistStamped) -> tuple[float, FloatArray]:
    """Read a GPS velocity (map ENU): ``(t, v_ned)``, stamp (s) and NED velocity (m/s)."""
    v = msg.twist.linear
    return stamp_to_seconds(msg.header.stamp), enu_to_ned((v.x, v.y, v.z))


def mocap_measurement(out: VelocityOutput, stamp: Time) -> VelocityMeasurement:
    """The measurement of one accepted mocap sample.

    Args:
        out: Core output of an accepted sample (``out.accepted``).
        stamp: The pose's ``header.stamp``, copied unchanged.

    Returns:
        ``SOURCE_MOCAP``: velocity (valid once differencing has a pair),
        position and attitude (valid), no body velocity.
    """
    msg = VelocityMeasurement()
    msg.header.stamp = stamp
    msg.header.frame_id = FRAME_ID
    msg.source = VelocityMeasurement.SOURCE_MOCAP
    msg.velocity_world = np_to_vector3(out.velocity_ned)
    msg.world_valid = bool(out.valid)
    msg.body_valid = False
    msg.position_world = np_to_vector3(out.position_ned)
    msg.position_valid = True
    msg.attitude = np_to_quaternion(out.q_ned_frd)
    msg.attitude_valid = True
    msg.velocity_std = float(out.velocity_std)
    msg.velocity_delay = float(out.delay)
    msg.rejected_samples = int(out.rejected)
    return msg


def gps_measurement(v_ned: FloatArray, stamp: Time, velocity_std: float,
                    rejected: int) -> VelocityMeasurement:
    """The measurement of one GPS velocity (m/s, NED) that passed the checks.

    Args:
        v_ned: NED ground velocity (m/s).
        stamp: The GPS message's ``header.stamp``, copied unchanged.
        velocity_std: 1-sigma noise per axis (m/s).
        rejected: GPS samples rejected since the start (count).

    Returns:
        ``SOURCE_GPS`` with only ``velocity_world`` valid.
    """
    msg = VelocityMeasurement()
    msg.header.stamp = stamp
    msg.header.frame_id = FRAME_ID
    msg.source = VelocityMeasurement.SOURCE_GPS
    msg.velocity_world = np_to_vector3(v_ned)
    msg.world_valid = True
    msg.body_valid = False
    msg.position_valid = False
    msg.attitude_valid = False
    msg.velocity_std = float(velocity_std)
    msg.rejected_samples = int(rejected)
    return msg


class EscDecoder:
    """vaa_msgs/EscStatus bytes -> (t [s], currents [A] per motor)."""

    def __init__(self) -> None:
        """Compile the layout."""
        u = self._u = CdrUnpacker('vaa_msgs/msg/EscStatus')
        self._sec, self._nsec = indices(u, 'header.stamp.sec', 'header.stamp.nanosec')
        self._i = indices(u, *(f'current[{k}]' for k in range(4)))

    def __call__(self, data: bytes) -> tuple[float, tuple]:
        """Decode one message."""
        v = self._u.unpack(data)
        return v[self._sec] + v[self._nsec] * 1e-9, tuple(v[i] for i in self._i)


def velocity_input(msg: VelocityMeasurement) -> VelocityInput:
    """A VelocityMeasurement as core input; the velocity dated ``velocity_delay`` earlier.

    A GNSS velocity whose ``velocity_std`` is above ``GpsVelocityParams.nominal_accuracy``
    weighs ``(nominal / std)^2``, as ``vaa replay`` weighs the receiver's own accuracy.
    """
    t = stamp_to_seconds(msg.header.stamp)
    v = msg.velocity_world
    q = msg.attitude
    p = msg.position_world
    weight = 1.0
    nominal = GpsVelocityParams().nominal_accuracy
    if msg.source == VelocityMeasurement.SOURCE_GPS and msg.velocity_std > nominal:
        weight = (nominal / msg.velocity_std) ** 2
    return VelocityInput(
        t=t - msg.velocity_delay,
        velocity_ned=(v.x, v.y, v.z) if msg.world_valid else None,
        q_ned_frd=(q.w, q.x, q.y, q.z) if msg.attitude_valid else None,
        position_ned=(p.x, p.y, p.z) if msg.position_valid else None,
        t_pose=t, weight=weight)


_COVARIANCE = (0.0,) * 36     # Odometry covariances: not estimated (all zero = unknown)


def _xyzw(q) -> tuple[float, float, float, float]:
    return (q[1], q[2], q[3], q[0])


class EstimatorEncoder:
    """Serialises EstimatorOutput as vaa_msgs/EstimatorState and nav_msgs/Odometry."""

    def __init__(self) -> None:
        """Compile the layouts once."""
        self._state = CdrPacker('vaa_msgs/msg/EstimatorState', {'header.frame_id': 'ned'})
        self._odom = CdrPacker('nav_msgs/msg/Odometry',
                               {'header.frame_id': 'map', 'child_frame_id': 'base_link'})

    def state(self, o: EstimatorOutput) -> bytes:
        """vaa_msgs/EstimatorState (NED/FRD), stamped with the IMU sample time."""
        return self._state.pack((
            *stamp_parts(o.t), o.status, o.initialized, o.inertial_aiding,
            *_xyzw(o.q_ned_frd), *_xyzw(o.q_body_filter), *_xyzw(o.q_inertial_filter),
            *o.velocity_body_frd, *o.velocity_world_ned, *o.position_ned, *o.wind_ned,
            *o.angular_velocity_frd,
            *o.gyro_bias, *o.accel_bias, *o.gyro_bias_inertial, *o.accel_bias_inertial,
            o.scale_body, o.scale_inertial, o.drag_coefficient, o.drag_adapting,
            o.innovation_body, o.innovation_world, o.mag_innovation, o.filter_disagreement,
            o.aiding_age, min(o.rejected_imu, 2**32 - 1), min(o.rejected_velocity, 2**32 - 1),
            min(o.aiding_resets, 2**32 - 1), o.accel_bias_observable,
            o.drag_coefficient_std, o.drag_known, o.wind_observable))

    def odom(self, o: EstimatorOutput) -> bytes:
        """nav_msgs/Odometry: pose map ENU, twist base_link FLU (ground velocity in the body)."""
        r = so3.from_quaternion(o.q_ned_frd)
        v_body = so3.mul_t_vec(r, o.velocity_world_ned)
        w, x, y, z = q_ned_frd_to_q_enu_flu(o.q_ned_frd).tolist()
        # .tolist(): unpacking a numpy array element by element costs about 10x more
        return self._odom.pack((
            *stamp_parts(o.t), *ned_to_enu(o.position_ned).tolist(), x, y, z, w, *_COVARIANCE,
            *frd_to_flu(v_body).tolist(), *frd_to_flu(o.angular_velocity_frd).tolist(),
            *_COVARIANCE))


class VelocityEncoder:
    """Serialises mc_quat_pos_control outputs as vaa_msgs/VelocityMeasurement."""

    def __init__(self) -> None:
        """Compile the layout once."""
        self._packer = CdrPacker('vaa_msgs/msg/VelocityMeasurement', {'header.frame_id': 'ned'})

    def mocap(self, out) -> bytes:
        """A mocap VelocityOutput (``mocap_velocity``), stamped with the pose time."""
        q = out.q_ned_frd
        return self._packer.pack((
            *stamp_parts(out.t), VelocityMeasurement.SOURCE_MOCAP,
            *(float(v) for v in out.velocity_ned), bool(out.valid), 0.0, 0.0, 0.0, False,
            *(float(v) for v in out.position_ned), True,
            float(q[1]), float(q[2]), float(q[3]), float(q[0]), True,
            float(out.velocity_std), float(out.delay), int(out.rejected)))

    def gps(self, meas, velocity_std: float, rejected: int) -> bytes:
        """A GNSS VelocityInput (``gps_velocity``), stamped with its instant (``meas.t``).

        As mc_quat_pos_control publishes it: the receiver latency already taken off the
        stamp, ``velocity_delay`` 0, the fix's position at the same instant when known.
        """
        pos = meas.position_ned
        return self._packer.pack((
            *stamp_parts(meas.t), VelocityMeasurement.SOURCE_GPS,
            *(float(v) for v in meas.velocity_ned), True, 0.0, 0.0, 0.0, False,
            *((float(v) for v in pos) if pos is not None else (0.0, 0.0, 0.0)), pos is not None,
            0.0, 0.0, 0.0, 1.0, False,
            float(velocity_std), 0.0, int(rejected)))
