"""Sensor models: IMU, magnetometer, ESC telemetry, motion capture, GPS velocity.

All in NED/FRD and SI units; conversion to ROS (FLU/ENU) happens in
``conversions.py``. Each model is seeded through an injected Generator and
keeps its own noise stream, so adding a sensor does not change another's
noise.
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np

from vaa_sim import rotation
from vaa_sim.noise import NormalStream
from vaa_sim.params import ImuParams, MagParams, MocapParams, VehicleParams
from vaa_sim.rotation import Array


@dataclasses.dataclass(frozen=True)
class ImuSample:
    """One IMU reading (FRD)."""

    t: float                 # [s] sample time
    accel_frd: Array         # [m/s^2] specific force
    gyro_frd: Array          # [rad/s]


class Imu:
    """Accelerometer + gyroscope: truth + (turn-on bias + random walk) + white noise.

    ``sigma = density * sqrt(rate)`` per sample; the bias random walk adds
    ``rw * sqrt(1/rate) * n`` each sample. Readings saturate at the range.
    """

    def __init__(self, params: ImuParams, rng: np.random.Generator):
        """Draw the turn-on biases."""
        self.params = params.validate()
        self._noise = NormalStream(rng)
        self._bg = [float(b) for b in rng.normal(0.0, params.gyro_turn_on_bias_std, 3)]
        self._ba = [float(b) for b in rng.normal(0.0, params.accel_turn_on_bias_std, 3)]
        self._sg = params.gyro_noise_density * math.sqrt(params.rate)
        self._sa = params.accel_noise_density * math.sqrt(params.rate)
        self._rwg = params.gyro_bias_random_walk / math.sqrt(params.rate)
        self._rwa = params.accel_bias_random_walk / math.sqrt(params.rate)

    def sample(self, t: float, specific_force_frd, omega_frd) -> ImuSample:
        """Reading at time ``t`` of the true specific force and body rate."""
        p = self.params
        noise = self._noise
        if self._rwg > 0.0:
            n = noise.vec3()
            self._bg = [b + self._rwg * n_i for b, n_i in zip(self._bg, n, strict=True)]
        if self._rwa > 0.0:
            n = noise.vec3()
            self._ba = [b + self._rwa * n_i for b, n_i in zip(self._ba, n, strict=True)]
        ng, na = noise.vec3(), noise.vec3()
        gr, ar = p.gyro_range, p.accel_range
        gyro = [min(max(w + b + self._sg * n, -gr), gr)
                for w, b, n in zip(omega_frd, self._bg, ng, strict=True)]
        accel = [min(max(f + b + self._sa * n, -ar), ar)
                 for f, b, n in zip(specific_force_frd, self._ba, na, strict=True)]
        return ImuSample(t, np.array(accel), np.array(gyro))

    @property
    def gyro_bias(self) -> Array:
        """True gyroscope bias now [rad/s, FRD]."""
        return np.array(self._bg)

    @property
    def accel_bias(self) -> Array:
        """True accelerometer bias now [m/s^2, FRD]."""
        return np.array(self._ba)


class Magnetometer:
    """``B_frd = R^T B_ned + hard_iron + K i_esc + noise`` (K: motor-current coupling, T/A)."""

    def __init__(self, params: MagParams, rng: np.random.Generator):
        """Prepare the model."""
        self.params = params.validate()
        self._noise = NormalStream(rng)
        self._field = np.array(params.field_ned)
        self._hard_iron = np.array(params.hard_iron_frd)
        self._coupling = np.array(params.current_coupling)

    def sample(self, r_ned_frd: Array, currents: Array, disturbance_frd=None) -> Array:
        """Field [T, FRD] for attitude R and ESC currents [A]; plus an optional disturbance."""
        b = r_ned_frd.T @ self._field + self._hard_iron + self._coupling @ currents
        if disturbance_frd is not None:
            b = b + disturbance_frd
        return b + self.params.noise_std * np.array(self._noise.vec3())

    def current_field(self, currents: Array) -> Array:
        """The motor-current interference alone [T, FRD] (for truth and calibration)."""
        return self._coupling @ currents


def esc_currents(vehicle: VehicleParams, motor_thrust, armed: bool) -> Array:
    """Per-motor current [A] from thrust by momentum theory.

    Ideal induced power of a rotor ``P_i = T^1.5 / sqrt(2 rho A)`` (rho =
    1.225 kg/m^3, A = pi r^2), divided by the figure of merit and the
    motor/ESC efficiency, at the battery voltage, plus an idle current when
    armed. For the default Iris at hover this gives about 4 A per motor.
    """
    if not armed:
        return np.zeros(4)
    area = math.pi * vehicle.rotor_radius ** 2
    induced = np.maximum(np.asarray(motor_thrust, dtype=float), 0.0) ** 1.5 / math.sqrt(
        2.0 * 1.225 * area)
    power = induced / (vehicle.figure_of_merit * vehicle.motor_efficiency)
    return vehicle.idle_current + power / vehicle.battery_voltage


@dataclasses.dataclass(frozen=True)
class MocapSample:
    """One motion-capture pose (NED/FRD), captured at ``t`` and delivered at ``t_delivery``."""

    t: float                  # [s] capture time (the message stamp)
    t_delivery: float         # [s] when it reaches the ground station
    position_ned: Array       # [m]
    q_ned_frd: Array          # (w, x, y, z)


class Mocap:
    """Vicon-like pose: noise, fixed latency and random dropouts."""

    def __init__(self, params: MocapParams, rng: np.random.Generator):
        """Prepare the model."""
        self.params = params.validate()
        self._rng = rng
        self._noise = NormalStream(rng)
        self._dropout_until = -1.0

    def sample(self, t: float, position_ned, q_ned_frd) -> MocapSample | None:
        """Pose at time ``t``, or None inside a random dropout."""
        p = self.params
        if t < self._dropout_until:
            return None
        if p.dropout_rate > 0.0 and self._rng.random() < p.dropout_rate / p.rate:
            self._dropout_until = t + self._rng.exponential(p.dropout_mean_duration)
            return None
        pos = np.asarray(position_ned) + p.position_noise_std * np.array(self._noise.vec3())
        tilt = p.attitude_noise_std * np.array(self._noise.vec3())
        q = rotation.multiply(np.asarray(q_ned_frd), rotation.exp_rotation(tilt))
        return MocapSample(t, t + p.latency, pos, q / np.linalg.norm(q))


class GpsVelocity:
    """GNSS velocity in NED with white noise (optional sensor)."""

    def __init__(self, params: MocapParams, rng: np.random.Generator):
        """Prepare the model."""
        self.params = params
        self._noise = NormalStream(rng)

    def sample(self, velocity_ned) -> Array:
        """Noisy velocity [m/s NED]."""
        return (np.asarray(velocity_ned)
                + self.params.gps_velocity_noise_std * np.array(self._noise.vec3()))
