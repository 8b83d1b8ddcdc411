"""ROS messages <-> core values of the ``mc_quat_pos_control`` node.

Incoming standard messages are REP 103 (``map`` ENU, ``base_link`` FLU) and
go through :mod:`vaa_common.frames`, the one module that converts frames;
the outgoing ``vaa_msgs/VelocityMeasurement`` is NED/FRD. Stamps are copied
as ``builtin_interfaces/Time``, so a published measurement carries exactly
the stamp of the pose it came from.
"""

from __future__ import annotations

import numpy as np
from builtin_interfaces.msg import Time
from geometry_msgs.msg import PoseStamped, TwistStamped

from vaa_common.conversions import np_to_quaternion, np_to_vector3, quaternion_to_np
from vaa_common.frames import FloatArray, FrameError, enu_to_ned, q_enu_flu_to_q_ned_frd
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
