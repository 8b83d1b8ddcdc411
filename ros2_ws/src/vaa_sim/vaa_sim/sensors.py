"""Sensor models: IMU (and rotor vibration), magnetometer, ESC telemetry, motion capture, GPS.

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


#: WGS84 semi-major axis [m] and first eccentricity squared [-]
WGS84_A = 6378137.0
WGS84_E2 = 6.69437999014e-3


def local_to_geodetic(home: tuple[float, float, float], position_ned) -> tuple[float, float,
                                                                                float]:
    """(latitude [deg], longitude [deg], WGS84 height [m]) of a point ``position_ned`` [m] of home.

    ``home`` is (latitude [deg], longitude [deg], height [m]) of the NED origin. The local
    tangent plane with the WGS84 radii of curvature at home (meridian M, prime vertical N):
    exact to a millimetre over the hundreds of metres of a flight (the plane leaves the
    ellipsoid by d^2 / 2R, 8 mm at 320 m).
    """
    lat0, lon0, h0 = home
    phi = math.radians(lat0)
    w = 1.0 - WGS84_E2 * math.sin(phi) ** 2
    m = WGS84_A * (1.0 - WGS84_E2) / w ** 1.5
    n = WGS84_A / math.sqrt(w)
    north, east, down = (float(c) for c in position_ned)
    return (lat0 + math.degrees(north / m),
            lon0 + math.degrees(east / (n * math.cos(phi))),
            h0 - down)


class Vibration:
    """Rotor vibration on the IMU: a sinusoid per rotor at its rotation frequency, plus broadband.

    Rotor i at speed ``w_i`` [rad/s] adds ``A_k s_i sin(theta_i + psi_ik)`` on accelerometer
    axis k (FRD), ``s_i = (w_i / w_hover)^2`` (an imbalance force grows with the speed
    squared), ``theta_i`` the rotor's angle, ``psi_ik`` a phase drawn once. An IMU sample is
    the mean over its period T, as the rigid body's is (``Quadrotor.imu_average``), so
    :meth:`sample` returns the exact boxcar mean of each sinusoid,
    ``A_k s_i (cos(theta - wT + psi) - cos(theta + psi)) / (wT)``: at hover (104 Hz for the
    Iris, T = 5 ms) 0.61 of the amplitude, aliased to 96 Hz. The broadband part is white
    per sample, its standard deviation scaled by the mean of ``s_i``: no vibration with the
    motors stopped.
    """

    def __init__(self, params: ImuParams, hover_rotor_speed: float, rng: np.random.Generator):
        """Draw the rotor angles and phases; ``hover_rotor_speed`` [rad/s] scales the amplitude."""
        self.params = params.validate()
        self._period = 1.0 / params.rate
        self._inv_hover2 = 1.0 / hover_rotor_speed ** 2
        self._theta = [float(a) for a in rng.uniform(0.0, 2.0 * math.pi, 4)]
        self._psi = [[float(a) for a in row] for row in rng.uniform(0.0, 2.0 * math.pi, (4, 3))]
        self._amp = tuple(float(a) for a in params.vibration_accel_amplitude)
        self._noise = NormalStream(rng)

    def sample(self, rotor_speed) -> tuple[list[float], list[float]]:
        """(accelerometer [m/s^2], gyro [rad/s]) vibration, FRD, over the IMU period just ended."""
        period = self._period
        accel = [0.0, 0.0, 0.0]
        scale_sum = 0.0
        for i, w in enumerate(rotor_speed):
            w = max(float(w), 0.0)
            s = w * w * self._inv_hover2
            scale_sum += s
            theta = self._theta[i]
            wt = w * period
            self._theta[i] = (theta + wt) % (2.0 * math.pi)
            if s == 0.0:
                continue
            for k in range(3):
                a = self._amp[k]
                if a == 0.0:
                    continue
                psi = self._psi[i][k] + theta + wt       # the angle at the end of the period
                mean = (math.sin(psi) if wt < 1e-9
                        else (math.cos(psi - wt) - math.cos(psi)) / wt)
                accel[k] += a * s * mean
        scale = 0.25 * scale_sum
        p = self.params
        if p.vibration_accel_noise_std > 0.0:
            n = self._noise.vec3()
            accel = [a + p.vibration_accel_noise_std * scale * n_k for a, n_k in zip(accel, n,
                                                                                     strict=True)]
        gyro = [0.0, 0.0, 0.0]
        if p.vibration_gyro_noise_std > 0.0:
            gyro = [p.vibration_gyro_noise_std * scale * n_k for n_k in self._noise.vec3()]
        return accel, gyro


@dataclasses.dataclass(frozen=True)
class GpsSample:
    """One GNSS solution (NED), measured at ``t`` and delivered at ``t_delivery``."""

    t: float                    # [s] measurement time (the message stamps)
    t_delivery: float           # [s] when the receiver outputs it
    velocity_ned: Array         # [m/s]
    position_ned: Array         # [m] of the local origin (home), with the position error
    latitude: float             # [deg]
    longitude: float            # [deg]
    altitude: float             # [m] WGS84 height
    horizontal_std: float       # [m] the receiver's 1-sigma position accuracy per axis
    vertical_std: float         # [m]


class Gps:
    """GNSS receiver: velocity with white noise, position with a Gauss-Markov error, latency.

    The velocity noise is drawn from ``velocity_rng`` exactly as the velocity-only model it
    replaces did (same numbers for the same seed); the position error has its own stream.
    Per axis, ``e_k+1 = phi e_k + sigma sqrt(1 - phi^2) n`` with ``phi = exp(-1 / (rate
    tau))``, started from its stationary distribution; fix k reports ``p + e_k - e_0``
    about ``gps_home``: the first fix of the origin is home.
    """

    def __init__(self, params: MocapParams, velocity_rng: np.random.Generator,
                 error_rng: np.random.Generator):
        """Draw the error's starting value."""
        self.params = params.validate()
        self._noise = NormalStream(velocity_rng)
        self._error_noise = NormalStream(error_rng)
        h, v = params.gps_position_error_std, params.gps_vertical_position_error_std
        self._sigma = (h, h, v)
        self._v_sigma = (params.gps_velocity_noise_std, params.gps_velocity_noise_std,
                         params.gps_vertical_velocity_noise_std)
        self._phi = math.exp(-1.0 / (params.gps_rate * params.gps_position_error_time_constant))
        self._drive = math.sqrt(1.0 - self._phi ** 2)
        n = self._error_noise.vec3()
        self._e0 = [s * n_k for s, n_k in zip(self._sigma, n, strict=True)]
        self._e = list(self._e0)

    @property
    def position_error(self) -> Array:
        """The reported position minus the true one now [m, NED] (``e_k - e_0``)."""
        return np.array([e - e0 for e, e0 in zip(self._e, self._e0, strict=True)])

    def sample(self, t: float, position_ned, velocity_ned) -> GpsSample:
        """The solution measured at ``t`` of the true position [m] and velocity [m/s], NED."""
        p = self.params
        v = np.asarray(velocity_ned, dtype=float) + np.array(self._v_sigma) * np.array(
            self._noise.vec3())
        pos = np.asarray(position_ned, dtype=float) + self.position_error
        n = self._error_noise.vec3()                 # the error moves on to the next fix
        self._e = [self._phi * e + self._drive * s * n_k
                   for e, s, n_k in zip(self._e, self._sigma, n, strict=True)]
        lat, lon, alt = local_to_geodetic(p.gps_home, pos)
        return GpsSample(t, t + p.gps_latency, v, pos, lat, lon, alt,
                         p.gps_position_error_std, p.gps_vertical_position_error_std)
