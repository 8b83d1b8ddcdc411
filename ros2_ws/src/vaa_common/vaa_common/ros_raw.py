"""Raw (serialized) sensor messages decoded without rclpy message objects.

rclpy's conversion of a ``sensor_msgs/Imu`` into Python objects costs about
40 us (``timeit`` on the build machine); :class:`ImuDecoder` reads the few
fields a filter needs with :class:`vaa_common.ros_cdr.CdrUnpacker` in a few
microseconds. Used by the estimator and the controller, which subscribe
``/uav/imu`` (and the estimator ``/uav/mag``) with ``raw=True``. Frames stay
as in the message (FLU); stamps
are integer nanoseconds and float seconds.
"""

from __future__ import annotations

from typing import NamedTuple

from vaa_common.ros_cdr import CdrUnpacker, indices

Vec = tuple[float, float, float]


class ImuSample(NamedTuple):
    """A sensor_msgs/Imu as it came (FLU)."""

    stamp_ns: int
    t: float                   # [s]
    gyro_flu: Vec              # [rad/s]
    accel_flu: Vec             # [m/s^2] specific force


class ImuDecoder:
    """sensor_msgs/Imu bytes -> :class:`ImuSample`."""

    def __init__(self) -> None:
        """Compile the layout."""
        u = self._u = CdrUnpacker('sensor_msgs/msg/Imu')
        self._sec, self._nsec = indices(u, 'header.stamp.sec', 'header.stamp.nanosec')
        self._w = indices(u, 'angular_velocity.x', 'angular_velocity.y', 'angular_velocity.z')
        self._a = indices(u, 'linear_acceleration.x', 'linear_acceleration.y',
                           'linear_acceleration.z')

    def __call__(self, data: bytes) -> ImuSample:
        """Decode one message."""
        v = self._u.unpack(data)
        ns = v[self._sec] * 1_000_000_000 + v[self._nsec]
        return ImuSample(ns, ns * 1e-9, tuple(v[i] for i in self._w),
                         tuple(v[i] for i in self._a))


class MagSample(NamedTuple):
    """A sensor_msgs/MagneticField as it came (FLU)."""

    stamp_ns: int
    t: float                   # [s]
    field_flu: Vec             # [T]


class MagDecoder:
    """sensor_msgs/MagneticField bytes -> :class:`MagSample`."""

    def __init__(self) -> None:
        """Compile the layout."""
        u = self._u = CdrUnpacker('sensor_msgs/msg/MagneticField')
        self._sec, self._nsec = indices(u, 'header.stamp.sec', 'header.stamp.nanosec')
        self._m = indices(u, 'magnetic_field.x', 'magnetic_field.y', 'magnetic_field.z')

    def __call__(self, data: bytes) -> MagSample:
        """Decode one message."""
        v = self._u.unpack(data)
        ns = v[self._sec] * 1_000_000_000 + v[self._nsec]
        return MagSample(ns, ns * 1e-9, tuple(v[i] for i in self._m))
