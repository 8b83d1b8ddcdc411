"""The controller node's ROS boundary: messages (and their bytes) <-> the core's tuples.

The 200 Hz streams are taken and sent as bytes: ``/uav/estimator/state`` and
``/uav/imu`` raw (the IMU through :class:`vaa_common.ros_raw.ImuDecoder`),
``/uav/actuators`` and ``/uav/control/attitude_setpoint`` packed, through
:class:`vaa_common.ros_cdr.CdrUnpacker` / ``CdrPacker``: rclpy's conversion of
an EstimatorState into Python objects costs about 67 us and of an Imu 40 us
(``timeit``, build machine), a struct unpack a few microseconds; at 200 Hz
each, on the vehicle's one executor thread. The few low-rate messages
(setpoint, command, status) are rclpy objects, converted here too.

Frames are as in the messages: EstimatorState NED/FRD, Imu FLU (converted to
FRD by the caller through ``vaa_common.frames``). Stamps are integer
nanoseconds. Quaternions: ROS stores (x, y, z, w); the cores use (w, x, y, z),
and every reordering is a named function or field list here.
"""

from __future__ import annotations

from typing import Any

from geometry_msgs.msg import Quaternion, Vector3

from vaa_common.ros_cdr import CdrPacker, CdrUnpacker, indices
from vaa_controller.control_loop import EstimatorSample, QuatWxyz, StatusReport, Vec
from vaa_controller.flight_controller import Setpoint
from vaa_msgs.msg import ControllerStatus, TrajectorySetpoint

#: the attitude's serialized fields in the cores' (w, x, y, z) order (ROS: x, y, z, w)
ATTITUDE_FIELDS_WXYZ = ('attitude.w', 'attitude.x', 'attitude.y', 'attitude.z')


def vec_from_msg(msg: Vector3) -> Vec:
    """A geometry_msgs/Vector3 as an (x, y, z) tuple, frame unchanged."""
    return (msg.x, msg.y, msg.z)


def vector3_msg(v) -> Vector3:
    """An (x, y, z) sequence as a geometry_msgs/Vector3 of floats, frame unchanged."""
    return Vector3(x=float(v[0]), y=float(v[1]), z=float(v[2]))


def quat_wxyz_from_msg(msg: Quaternion) -> QuatWxyz:
    """A geometry_msgs/Quaternion (x, y, z, w fields) as the cores' (w, x, y, z) tuple."""
    return (msg.w, msg.x, msg.y, msg.z)


def stamp_ns_from_msg(stamp: Any) -> int:
    """A builtin_interfaces/Time as integer nanoseconds."""
    return stamp.sec * 1_000_000_000 + stamp.nanosec


def setpoint_from_msg(msg: TrajectorySetpoint) -> Setpoint:
    """The core's Setpoint of a vaa_msgs/TrajectorySetpoint (fields copied; checked later)."""
    return Setpoint(msg.mode, msg.frame, vec_from_msg(msg.position), vec_from_msg(msg.velocity),
                    vec_from_msg(msg.acceleration), msg.yaw_mode, msg.yaw, msg.yaw_rate)


def status_msg(report: StatusReport) -> ControllerStatus:
    """vaa_msgs/ControllerStatus of a :class:`StatusReport` (header stamp left to the caller)."""
    msg = ControllerStatus()
    msg.armed = report.armed
    msg.landed = report.landed
    msg.mode = report.mode
    msg.failsafe = report.failsafe
    last = report.last_control
    if last is not None:
        msg.velocity_error = vector3_msg(last.error_frd)
        msg.integrator = vector3_msg(last.delta_hat)
        msg.thrust = float(last.thrust)
        msg.tilt = report.tilt_rad
        msg.saturation = int(last.saturation) & 0xFF
    msg.rejected_setpoints = report.rejected_setpoints
    msg.message = report.message
    return msg


class StateDecoder:
    """vaa_msgs/EstimatorState bytes -> :class:`EstimatorSample`."""

    def __init__(self) -> None:
        """Compile the layout."""
        u = self._u = CdrUnpacker('vaa_msgs/msg/EstimatorState')
        self._sec, self._nsec, self._status, self._init, self._resets = indices(
            u, 'header.stamp.sec', 'header.stamp.nanosec', 'status', 'initialized',
            'aiding_resets')
        self._attitude_wxyz = indices(u, *ATTITUDE_FIELDS_WXYZ)
        self._vec = [indices(u, f'{name}.x', f'{name}.y', f'{name}.z') for name in (
            'velocity_world', 'position_world', 'velocity_body', 'angular_velocity',
            'gyro_bias', 'accel_bias')]

    def __call__(self, data: bytes) -> EstimatorSample:
        """Decode one message."""
        v = self._u.unpack(data)
        ns = v[self._sec] * 1_000_000_000 + v[self._nsec]
        vw, pw, vb, w, bg, ba = (tuple(v[i] for i in idx) for idx in self._vec)
        return EstimatorSample(ns, ns * 1e-9, int(v[self._status]), bool(v[self._init]),
                               tuple(v[i] for i in self._attitude_wxyz), vw, pw, vb, w, bg, ba,
                               int(v[self._resets]))


class RcDecoder:
    """vaa_msgs/RcInput bytes -> (channels, valid)."""

    def __init__(self) -> None:
        """Compile the layout."""
        u = self._u = CdrUnpacker('vaa_msgs/msg/RcInput')
        self._ch = indices(u, *(f'channels[{k}]' for k in range(8)))
        (self._valid,) = indices(u, 'valid')

    def __call__(self, data: bytes) -> tuple[list[float], bool]:
        """Decode one message."""
        v = self._u.unpack(data)
        return [v[i] for i in self._ch], bool(v[self._valid])


class CommandEncoder:
    """ActuatorCommand and AttitudeSetpoint bytes (header.frame_id empty)."""

    def __init__(self) -> None:
        """Compile the layouts."""
        self._act = CdrPacker('vaa_msgs/msg/ActuatorCommand', {'header.frame_id': ''})
        self._att = CdrPacker('vaa_msgs/msg/AttitudeSetpoint', {'header.frame_id': ''})

    def actuators(self, stamp_ns: int, thrust, armed: bool) -> bytes:
        """vaa_msgs/ActuatorCommand: per-motor thrust [N] (PX4 quadrotor-X order)."""
        sec, nsec = divmod(stamp_ns, 1_000_000_000)
        return self._act.pack((sec, nsec, *(float(f) for f in thrust), bool(armed)))

    def attitude(self, stamp_ns: int, q_d: QuatWxyz, thrust: float,
                 body_rate: Vec = (0.0, 0.0, 0.0)) -> bytes:
        """vaa_msgs/AttitudeSetpoint: q_d (w, x, y, z) FRD->NED, thrust [N], rate FF [rad/s].

        The message's quaternion fields go in ROS order, (x, y, z, w).
        """
        sec, nsec = divmod(stamp_ns, 1_000_000_000)
        w, x, y, z = (float(c) for c in q_d)
        return self._att.pack((sec, nsec, x, y, z, w, float(thrust),
                               *(float(c) for c in body_rate)))
