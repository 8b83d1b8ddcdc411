"""Parameters of the simulated vehicle, its environment and its sensors (SI units).

Every parameter is data with a unit, a default and a valid range; the
defaults and their sources are listed in docs/SIMULATOR.md. Frames: world
{A} = NED, body {B} = FRD. Scenario files (``scenarios/*.yaml``) override any
field by name, see :func:`from_mapping`.

Default vehicle: the 3DR Iris (about 1.5 kg, 10-inch rotors, a vehicle of
the paper's class) with the mass, inertia, rotor positions, thrust and
moment constants and motor time constants of PX4's Gazebo SITL model of it.
Rotor-drag coefficient c = 0.05 s/m (the value in the paper's authors'
earliest public code): at hover (T = m g) the drag deceleration is
g c = 0.49 m/s^2 per m/s of air-relative speed.
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Mapping
from typing import Any, TypeVar

GRAVITY = 9.80665  # [m/s^2] standard gravity

T = TypeVar('T')


class ParameterError(ValueError):
    """A parameter is missing, unknown, of the wrong shape or out of range."""


def _check(cond: bool, message: str) -> None:
    if not cond:
        raise ParameterError(message)


@dataclasses.dataclass(frozen=True)
class VehicleParams:
    """Rigid body, rotors and drag of an X quadrotor (FRD body frame).

    Motor order (ActuatorCommand): 0 front-right CCW, 1 rear-left CCW,
    2 front-left CW, 3 rear-right CW (seen from above).
    """

    mass: float = 1.5                                        # [kg]
    inertia: tuple[float, float, float] = (0.029125, 0.029125, 0.055225)  # [kg m^2] Jxx Jyy Jzz
    rotor_x: tuple[float, float, float, float] = (0.13, -0.13, 0.13, -0.13)   # [m] FRD
    rotor_y: tuple[float, float, float, float] = (0.22, -0.22, -0.22, 0.22)   # [m] FRD
    rotor_spin: tuple[int, int, int, int] = (1, 1, -1, -1)   # [-] +1 CCW, -1 CW seen from above
    thrust_coefficient: float = 8.54858e-06                  # [N/(rad/s)^2] T_i = k_f w_i^2
    moment_coefficient: float = 0.016                        # [m] reaction torque = k_m T_i
    motor_time_constant: float = 0.02                        # [s] first-order thrust response
    min_thrust: float = 0.0                                  # [N] per motor when armed
    max_thrust: float = 10.34                                # [N] per motor (1100 rad/s)
    drag_coefficient: float = 0.05                           # [s/m] c of K_r = diag(c, c, 0)
    drag_model: str = 'thrust'                               # 'thrust' (eq. 2) or 'rotor_speed'
    parasitic_drag: float = 0.0                              # [N/(m/s)^2] F = -k |V| V (0 = off)
    rotor_radius: float = 0.127                              # [m] for the ESC current model
    battery_voltage: float = 11.1                            # [V] 3S LiPo nominal
    motor_efficiency: float = 0.75                           # [-] motor x ESC
    figure_of_merit: float = 0.6                             # [-] rotor hover efficiency
    idle_current: float = 0.5                                # [A] per armed motor

    def validate(self) -> VehicleParams:
        """Raise ParameterError if a value is out of its range; return self."""
        _check(0.05 <= self.mass <= 50.0, f'mass {self.mass} kg not in [0.05, 50]')
        _check(all(0.0 < j < 10.0 for j in self.inertia), f'inertia {self.inertia} not in (0, 10)')
        _check(all(s in (-1, 1) for s in self.rotor_spin), 'rotor_spin entries must be +1 or -1')
        _check(self.thrust_coefficient > 0.0, 'thrust_coefficient must be > 0')
        _check(0.0 <= self.moment_coefficient < 1.0, 'moment_coefficient not in [0, 1)')
        _check(0.0 < self.motor_time_constant <= 1.0, 'motor_time_constant not in (0, 1] s')
        _check(0.0 <= self.min_thrust < self.max_thrust, 'need 0 <= min_thrust < max_thrust')
        _check(4 * self.max_thrust > self.mass * GRAVITY, 'max_thrust cannot lift the vehicle')
        _check(0.0 <= self.drag_coefficient <= 1.0, 'drag_coefficient not in [0, 1] s/m')
        _check(self.drag_model in ('thrust', 'rotor_speed'),
               f"drag_model {self.drag_model!r} is not 'thrust' or 'rotor_speed'")
        _check(self.parasitic_drag >= 0.0, 'parasitic_drag must be >= 0')
        _check(self.rotor_radius > 0.0 and self.battery_voltage > 0.0,
               'radius/voltage must be > 0')
        _check(0.0 < self.motor_efficiency <= 1.0 and 0.0 < self.figure_of_merit <= 1.0,
               'efficiencies must be in (0, 1]')
        return self

    @property
    def hover_thrust(self) -> float:
        """Collective thrust that balances gravity [N]."""
        return self.mass * GRAVITY


@dataclasses.dataclass(frozen=True)
class WindParams:
    """Mean wind plus first-order Gauss-Markov gusts per NED axis.

    Gusts follow the first-order (longitudinal) Dryden form in time,
    ``dg = -g / tau dt + sigma sqrt(2 / tau) dW``, i.e. stationary standard
    deviation ``sigma`` and correlation time ``tau`` (= L / V for a frozen
    turbulence length L convected at speed V).
    """

    mean_ned: tuple[float, float, float] = (0.0, 0.0, 0.0)       # [m/s] NED
    gust_std: tuple[float, float, float] = (0.0, 0.0, 0.0)       # [m/s] per axis
    gust_time_constant: float = 2.0                              # [s]

    def validate(self) -> WindParams:
        """Raise ParameterError if a value is out of its range; return self."""
        _check(all(abs(w) <= 30.0 for w in self.mean_ned), 'mean wind beyond 30 m/s')
        _check(all(0.0 <= s <= 10.0 for s in self.gust_std), 'gust_std not in [0, 10] m/s')
        _check(0.05 <= self.gust_time_constant <= 100.0, 'gust_time_constant not in [0.05, 100] s')
        return self


@dataclasses.dataclass(frozen=True)
class ImuParams:
    """Accelerometer + gyroscope (defaults: InvenSense MPU-6000 datasheet).

    White noise is discretised as ``sigma = density * sqrt(rate)``; biases
    are a constant turn-on value drawn once (standard deviation below, the
    residual after the autopilot's boot calibration) plus a random walk.
    Rotor vibration (off by default): each rotor shakes the frame at its own
    rotation frequency (about 104 Hz at hover for the Iris), with an amplitude
    that grows with its speed squared, plus broadband noise scaled the same way;
    the 200 Hz samples report its mean over the sample period, as they do for
    the rigid body, so it aliases as a real IMU's decimation does.
    """

    rate: float = 200.0                         # [Hz] 200 .. 1000
    gyro_noise_density: float = 8.7e-5          # [rad/s/sqrt(Hz)] 0.005 deg/s/sqrt(Hz)
    accel_noise_density: float = 3.9e-3         # [m/s^2/sqrt(Hz)] 400 ug/sqrt(Hz)
    gyro_turn_on_bias_std: float = 0.01         # [rad/s]
    accel_turn_on_bias_std: float = 0.05        # [m/s^2]
    gyro_bias_random_walk: float = 4.0e-5       # [rad/s/sqrt(s)]
    accel_bias_random_walk: float = 6.0e-4      # [m/s^2/sqrt(s)]
    gyro_range: float = math.radians(2000.0)    # [rad/s] full scale
    accel_range: float = 16.0 * GRAVITY         # [m/s^2] full scale
    #: [m/s^2] FRD, amplitude of the vibration each rotor adds at the hover rotor speed (a
    #: sinusoid at its rotation frequency, growing with the speed squared; 0 = none)
    vibration_accel_amplitude: tuple[float, float, float] = (0.0, 0.0, 0.0)
    vibration_accel_noise_std: float = 0.0      # [m/s^2] broadband vibration per axis at hover
    vibration_gyro_noise_std: float = 0.0       # [rad/s] broadband vibration per axis at hover

    def validate(self) -> ImuParams:
        """Raise ParameterError if a value is out of its range; return self."""
        _check(1.0 <= self.rate <= 1000.0, f'IMU rate {self.rate} Hz not in [1, 1000]')
        for name in ('gyro_noise_density', 'accel_noise_density', 'gyro_turn_on_bias_std',
                     'accel_turn_on_bias_std', 'gyro_bias_random_walk', 'accel_bias_random_walk'):
            _check(0.0 <= getattr(self, name) < 1.0, f'{name} not in [0, 1)')
        _check(all(0.0 <= a <= 100.0 for a in self.vibration_accel_amplitude)
               and 0.0 <= self.vibration_accel_noise_std <= 100.0,
               'vibration_accel_amplitude / _noise_std not in [0, 100] m/s^2')
        _check(0.0 <= self.vibration_gyro_noise_std <= 10.0,
               'vibration_gyro_noise_std not in [0, 10] rad/s')
        return self

    @property
    def vibrates(self) -> bool:
        """Whether any rotor vibration is modelled."""
        return (any(a > 0.0 for a in self.vibration_accel_amplitude)
                or self.vibration_accel_noise_std > 0.0 or self.vibration_gyro_noise_std > 0.0)


@dataclasses.dataclass(frozen=True)
class MagParams:
    """Magnetometer (defaults: Honeywell HMC5883L at 75 Hz) and its disturbances.

    Earth field: the paper's site, Canberra (35.3 S, 149.1 E): about 57 uT,
    inclination -66 deg (pointing up), declination +12.5 deg east; in NED
    about (22.6, 5.0, -52.6) uT. The measurement in FRD is
    ``R^T B_ned + hard_iron + K i_esc + noise`` with ``K`` (T/A) one column
    per motor: the motor-current interference the estimator must remove.
    """

    rate: float = 75.0                                            # [Hz]
    field_ned: tuple[float, float, float] = (22.6e-6, 5.0e-6, -52.6e-6)   # [T]
    noise_std: float = 0.2e-6                                     # [T] per axis per sample
    hard_iron_frd: tuple[float, float, float] = (2.0e-6, -1.5e-6, 3.0e-6)  # [T]
    current_coupling: tuple[tuple[float, ...], ...] = (           # [T/A] rows x, y, z; cols motors
        (0.30e-6, 0.10e-6, -0.20e-6, 0.15e-6),
        (-0.10e-6, 0.25e-6, 0.10e-6, -0.20e-6),
        (0.40e-6, 0.30e-6, 0.35e-6, 0.30e-6),
    )

    def validate(self) -> MagParams:
        """Raise ParameterError if a value is out of its range; return self."""
        _check(1.0 <= self.rate <= 1000.0, f'mag rate {self.rate} Hz not in [1, 1000]')
        _check(0.0 < math.hypot(*self.field_ned) < 1e-3, 'field_ned magnitude not in (0, 1 mT)')
        _check(0.0 <= self.noise_std < 1e-4, 'noise_std not in [0, 100 uT)')
        _check(len(self.current_coupling) == 3 and all(len(r) == 4 for r in self.current_coupling),
               'current_coupling must be 3 rows x 4 motors')
        return self


@dataclasses.dataclass(frozen=True)
class MocapParams:
    """Motion capture ("Vicon") pose in map ENU, an optional GPS receiver, ESC and RC rates.

    Dropouts start with probability ``dropout_rate / rate`` per sample and
    last an exponential time with mean ``dropout_mean_duration``.

    The GPS (a u-blox M8/M9 class receiver, off by default) measures velocity
    and position at ``gps_rate``; each sample is stamped with its measurement
    time and delivered ``gps_latency`` later. Its position error is a
    first-order Gauss-Markov process per axis (stationary standard deviation
    ``gps_position_error_std``, correlation time
    ``gps_position_error_time_constant``): the slowly wandering error of a
    receiver without corrections. ``gps_home`` is the fix reported for the
    simulation's NED origin at the start, the local origin an autopilot takes
    from its first fix, so a flight sees the error's drift since then.
    ``ground_position: gps`` replaces the Vicon: /gs/mocap/pose then carries
    the GPS position at the GPS rate, with no orientation (docs/SIMULATOR.md).
    """

    rate: float = 100.0                    # [Hz]
    position_noise_std: float = 0.0005     # [m] per axis
    attitude_noise_std: float = 0.002      # [rad] per axis (small rotation)
    latency: float = 0.005                 # [s] stamp is the capture time; delivered this late
    dropout_rate: float = 0.05             # [1/s] mean dropout starts per second
    dropout_mean_duration: float = 0.05    # [s]
    gps_enabled: bool = False
    gps_rate: float = 10.0                 # [Hz]
    gps_velocity_noise_std: float = 0.05   # [m/s] per horizontal axis (north, east)
    gps_vertical_velocity_noise_std: float = 0.05   # [m/s] down
    gps_latency: float = 0.0               # [s] stamp = measurement time; delivered this late
    gps_position_error_std: float = 0.0    # [m] per horizontal axis (stationary)
    gps_vertical_position_error_std: float = 0.0    # [m] (stationary)
    gps_position_error_time_constant: float = 300.0  # [s] correlation time of the error
    #: [deg, deg, m] latitude, longitude, WGS84 height of the NED origin's first fix
    #: (default: the paper's site, Canberra, where the magnetometer's field is from)
    gps_home: tuple[float, float, float] = (-35.2777, 149.1185, 580.0)
    ground_position: str = 'vicon'         # what /gs/mocap/pose carries: 'vicon' or 'gps'
    esc_rate: float = 20.0                 # [Hz] ESC telemetry
    rc_rate: float = 50.0                  # [Hz] RC receiver

    def validate(self) -> MocapParams:
        """Raise ParameterError if a value is out of its range; return self."""
        _check(1.0 <= self.rate <= 1000.0, f'mocap rate {self.rate} Hz not in [1, 1000]')
        _check(0.0 <= self.latency <= 1.0, 'mocap latency not in [0, 1] s')
        _check(self.dropout_rate >= 0.0 and self.dropout_mean_duration > 0.0,
               'dropout_rate must be >= 0 and dropout_mean_duration > 0')
        _check(0.1 <= self.gps_rate <= 100.0 and 1.0 <= self.esc_rate <= 1000.0
               and 1.0 <= self.rc_rate <= 1000.0, 'gps/esc/rc rate out of range')
        _check(0.0 <= self.gps_latency <= 1.0, 'gps_latency not in [0, 1] s')
        _check(all(0.0 <= s <= 10.0 for s in (self.gps_velocity_noise_std,
                                              self.gps_vertical_velocity_noise_std)),
               'gps velocity noise not in [0, 10] m/s')
        _check(all(0.0 <= s <= 100.0 for s in (self.gps_position_error_std,
                                               self.gps_vertical_position_error_std)),
               'gps position error not in [0, 100] m')
        _check(1.0 <= self.gps_position_error_time_constant <= 1e5,
               'gps_position_error_time_constant not in [1, 1e5] s')
        lat, lon, alt = self.gps_home
        _check(-89.0 <= lat <= 89.0 and -180.0 <= lon <= 180.0 and -500.0 <= alt <= 9000.0,
               f'gps_home {self.gps_home} not in [-89, 89] deg, [-180, 180] deg, '
               '[-500, 9000] m')
        _check(self.ground_position in ('vicon', 'gps'),
               f"ground_position {self.ground_position!r} is not 'vicon' or 'gps'")
        _check(self.ground_position == 'vicon' or self.gps_enabled,
               'ground_position gps needs gps_enabled: true')
        return self


@dataclasses.dataclass(frozen=True)
class SimParams:
    """Everything the simulation core needs."""

    physics_rate: float = 1000.0     # [Hz] integration rate; sensor rates must divide it
    vehicle: VehicleParams = dataclasses.field(default_factory=VehicleParams)
    wind: WindParams = dataclasses.field(default_factory=WindParams)
    imu: ImuParams = dataclasses.field(default_factory=ImuParams)
    mag: MagParams = dataclasses.field(default_factory=MagParams)
    mocap: MocapParams = dataclasses.field(default_factory=MocapParams)
    initial_position_ned: tuple[float, float, float] = (0.0, 0.0, 0.0)   # [m] on the ground
    initial_yaw: float = 0.0                                             # [rad]
    #: [m/s] NED; only above the ground (z < 0), where the vehicle starts flying at hover
    initial_velocity_ned: tuple[float, float, float] = (0.0, 0.0, 0.0)

    def validate(self) -> SimParams:
        """Validate every part; return self."""
        _check(100.0 <= self.physics_rate <= 10000.0, 'physics_rate not in [100, 10000] Hz')
        for part in (self.vehicle, self.wind, self.imu, self.mag, self.mocap):
            part.validate()
        for name, rate in (('imu', self.imu.rate), ('mag', self.mag.rate),
                           ('mocap', self.mocap.rate), ('esc', self.mocap.esc_rate),
                           ('rc', self.mocap.rc_rate)):
            _check(rate <= self.physics_rate, f'{name} rate above the physics rate')
        _check(self.initial_position_ned[2] <= 0.0, 'initial position below the ground (z > 0)')
        _check(self.initial_position_ned[2] < 0.0
               or all(v == 0.0 for v in self.initial_velocity_ned),
               'initial_velocity_ned needs an airborne start (initial_position_ned z < 0)')
        _check(all(abs(v) <= 30.0 for v in self.initial_velocity_ned),
               'initial_velocity_ned beyond 30 m/s')
        return self


def _coerce(value: Any, default: Any, path: str) -> Any:
    """Convert YAML data to the type of ``default`` (tuples stay tuples)."""
    if dataclasses.is_dataclass(default):
        if not isinstance(value, Mapping):
            raise ParameterError(f'{path}: expected a mapping')
        return from_mapping(type(default), value, path, base=default)
    if isinstance(default, tuple):
        if not isinstance(value, list | tuple) or len(value) != len(default):
            raise ParameterError(f'{path}: expected a list of {len(default)} values')
        return tuple(_coerce(v, d, f'{path}[{i}]') for i, (v, d) in enumerate(zip(value, default,
                                                                              strict=True)))
    if isinstance(default, bool):
        if not isinstance(value, bool):
            raise ParameterError(f'{path}: expected true or false')
        return value
    if isinstance(default, int | float):
        if isinstance(value, bool) or not isinstance(value, int | float):
            raise ParameterError(f'{path}: expected a number, got {value!r}')
        if not math.isfinite(float(value)):
            raise ParameterError(f'{path}: must be finite')
        return type(default)(value)
    return value


def from_mapping(cls: type[T], data: Mapping[str, Any], path: str = '',
                 base: T | None = None) -> T:
    """Build a parameter dataclass from a (YAML) mapping, refusing unknown keys."""
    base = base if base is not None else cls()
    names = {f.name for f in dataclasses.fields(cls)}
    unknown = sorted(set(data) - names)
    if unknown:
        raise ParameterError(f'{path or cls.__name__}: unknown parameter(s) {unknown}; '
                             f'known: {sorted(names)}')
    changes = {k: _coerce(v, getattr(base, k), f'{path}.{k}' if path else k)
               for k, v in data.items()}
    return dataclasses.replace(base, **changes)
