"""The controller node's 200 Hz messages as bytes: decoded and encoded without rclpy objects.

The node takes ``/uav/estimator/state`` and ``/uav/imu`` raw (the IMU through
:class:`vaa_common.ros_raw.ImuDecoder`) and publishes
``/uav/actuators`` and ``/uav/control/attitude_setpoint`` as bytes, through
:class:`vaa_common.ros_cdr.CdrUnpacker` / ``CdrPacker``: rclpy's conversion of
an EstimatorState into Python objects costs about 67 us and of an Imu 40 us
(``timeit``, build machine), a struct unpack a few microseconds; at 200 Hz
each, on the vehicle's one executor thread. Frames are as in the messages:
EstimatorState NED/FRD, Imu FLU (converted to FRD by the caller through
``vaa_common.frames``). Stamps are integer nanoseconds.
"""

from __future__ import annotations

from typing import NamedTuple

from vaa_common.ros_cdr import CdrPacker, CdrUnpacker, indices

Vec = tuple[float, float, float]
Quat = tuple[float, float, float, float]


class EstimatorSample(NamedTuple):
    """The fields of vaa_msgs/EstimatorState the controller flies on (NED/FRD, SI)."""

    stamp_ns: int
    t: float                   # [s] the IMU sample's time
    status: int
    initialized: bool
    q_ned_frd: Quat            # (w, x, y, z)
    velocity_world: Vec        # [m/s] NED, v2
    position_world: Vec        # [m] NED
    velocity_body: Vec         # [m/s] FRD, V1
    angular_velocity: Vec      # [rad/s] FRD, bias-corrected
    gyro_bias: Vec             # [rad/s] FRD
    accel_bias: Vec            # [m/s^2] FRD
    aiding_resets: int


class StateDecoder:
    """vaa_msgs/EstimatorState bytes -> :class:`EstimatorSample`."""

    def __init__(self) -> None:
        """Compile the layout."""
        u = self._u = CdrUnpacker('vaa_msgs/msg/EstimatorState')
        self._sec, self._nsec, self._status, self._init, self._resets = indices(
            u, 'header.stamp.sec', 'header.stamp.nanosec', 'status', 'initialized',
            'aiding_resets')
        self._q = indices(u, 'attitude.w', 'attitude.x', 'attitude.y', 'attitude.z')
        self._vec = [indices(u, f'{name}.x', f'{name}.y', f'{name}.z') for name in (
            'velocity_world', 'position_world', 'velocity_body', 'angular_velocity',
            'gyro_bias', 'accel_bias')]

    def __call__(self, data: bytes) -> EstimatorSample:
        """Decode one message."""
        v = self._u.unpack(data)
        ns = v[self._sec] * 1_000_000_000 + v[self._nsec]
        vw, pw, vb, w, bg, ba = (tuple(v[i] for i in idx) for idx in self._vec)
        return EstimatorSample(ns, ns * 1e-9, int(v[self._status]), bool(v[self._init]),
                               tuple(v[i] for i in self._q), vw, pw, vb, w, bg, ba,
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

    def attitude(self, stamp_ns: int, q_d: Quat, thrust: float,
                 body_rate: Vec = (0.0, 0.0, 0.0)) -> bytes:
        """vaa_msgs/AttitudeSetpoint: q_d (w, x, y, z) FRD->NED, thrust [N], rate FF [rad/s]."""
        sec, nsec = divmod(stamp_ns, 1_000_000_000)
        w, x, y, z = (float(c) for c in q_d)
        return self._att.pack((sec, nsec, x, y, z, w, float(thrust),
                               *(float(c) for c in body_rate)))
