"""ROS messages <-> av_estimator core values, for the node and for ``vaa replay``.

Inputs are decoded from message objects (sensor_msgs FLU -> FRD, map ENU
-> NED through vaa_common.frames); outputs are serialized straight to CDR
with ``vaa_common.ros_cdr`` (no message objects: 200 Hz in the node, tens
of thousands of messages in a replay). Frames: EstimatorState is NED/FRD;
the Odometry is map ENU / base_link FLU with the twist in the body frame
(nav_msgs convention): ``linear`` = the ground velocity in FLU.
"""

from __future__ import annotations

from geometry_msgs.msg import PoseStamped
from sensor_msgs.msg import Imu, MagneticField

from vaa_common import so3
from vaa_common.frames import flu_to_frd, frd_to_flu, ned_to_enu, q_ned_frd_to_q_enu_flu
from vaa_common.ros_cdr import CdrPacker, CdrUnpacker, indices, stamp_parts
from vaa_estimator.av_estimator import EstimatorOutput, VelocityInput
from vaa_msgs.msg import EscStatus, VelocityMeasurement


def seconds(stamp) -> float:
    """builtin_interfaces/Time -> seconds."""
    return stamp.sec + stamp.nanosec * 1e-9


def imu_sample(msg: Imu) -> tuple[float, tuple, tuple]:
    """(t, gyro FRD [rad/s], specific force FRD [m/s^2]) of a sensor_msgs/Imu (FLU)."""
    w, a = msg.angular_velocity, msg.linear_acceleration
    return (seconds(msg.header.stamp), tuple(flu_to_frd((w.x, w.y, w.z))),
            tuple(flu_to_frd((a.x, a.y, a.z))))


def mag_sample(msg: MagneticField) -> tuple[float, tuple]:
    """(t, field FRD [T]) of a sensor_msgs/MagneticField (FLU)."""
    m = msg.magnetic_field
    return seconds(msg.header.stamp), tuple(flu_to_frd((m.x, m.y, m.z)))


def esc_sample(msg: EscStatus) -> tuple[float, tuple]:
    """(t, currents [A]) of a vaa_msgs/EscStatus."""
    return seconds(msg.header.stamp), tuple(msg.current)


class EscDecoder:
    """vaa_msgs/EscStatus bytes -> (t [s], currents [A] per motor), as :func:`esc_sample`."""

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
    """A VelocityMeasurement as core input; the velocity dated ``velocity_delay`` earlier."""
    t = seconds(msg.header.stamp)
    v = msg.velocity_world
    q = msg.attitude
    p = msg.position_world
    return VelocityInput(
        t=t - msg.velocity_delay,
        velocity_ned=(v.x, v.y, v.z) if msg.world_valid else None,
        q_ned_frd=(q.w, q.x, q.y, q.z) if msg.attitude_valid else None,
        position_ned=(p.x, p.y, p.z) if msg.position_valid else None,
        t_pose=t)


def pose_seconds(msg: PoseStamped) -> float:
    """Stamp of a PoseStamped [s]."""
    return seconds(msg.header.stamp)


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
