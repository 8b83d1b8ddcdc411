"""The attitude-only baselines: ahrs' Mahony and Madgwick MARG filters on a bag's IMU and mag.

``ahrs.filters.Mahony`` (the explicit complementary filter of Mahony et al.
2008 with gyro-bias estimation) runs on ``/uav/imu`` (sensor_msgs/Imu) and
``/uav/mag`` (sensor_msgs/MagneticField), holding the latest magnetometer
sample for each IMU sample. Its output is converted to ``q_ned_frd`` so
:func:`vaa_tools.evaluate.metrics` compares it with the truth like the
estimator's output. It uses no velocity aiding, rotor-drag model or
magnetometer calibration: what the paper's estimator has to beat.

Frames of ahrs' Mahony, read from ``ahrs/filters/mahony.py`` (ahrs 0.4.0):

- ``q_dot = 1/2 q (0, Omega)`` with ``Omega`` the gyro in the sensor frame S:
  ``q`` is ``q_M_S`` (Hamilton, ``(w, x, y, z)``; ``R(q)`` maps S vectors to M).
- The accelerometer term drives ``a / |a|`` to ``R^T e3``: the specific force
  at rest, which points up, is M's +z. M's z is up.
- The magnetometer term drives ``m / |m|`` to ``R^T (0, |h_xy|, h_z)`` with
  ``h = R m``: the horizontal field is M's +y. M's y is magnetic north, so
  its x (``y x z``) is magnetic east: M is ENU turned about up by the
  declination D (east positive). ``ahrs.common.orientation.am2q`` (TRIAD,
  ``frame='ENU'``), used for the first sample, gives the same frame.
- Only the directions of ``a`` and ``m`` enter, so units do not matter
  (ahrs' docstrings say m/s^2 and, inconsistently, mT or uT); the
  accelerometer is given in m/s^2 and the magnetometer in uT. S is whatever
  frame the vectors are in: here the FLU of the bag (REP 103).

Conversion to the project's frames::

    q_ned_frd = q_ned_M  q_M_flu  q_flu_frd
    R_ned_M   = [x_M y_M z_M] in NED, x_M = (-sin D, cos D, 0) (magnetic east),
                y_M = (cos D, sin D, 0) (magnetic north), z_M = (0, 0, -1) (up)
    q_flu_frd = (0, 1, 0, 0)  (180 deg about x: FRD <-> FLU negates y and z)

The filter's gyro bias ``b`` is in FLU; in FRD it is ``(b_x, -b_y, -b_z)``.
The test ``test_mahony_converts_a_known_constant_attitude_to_q_ned_frd``
checks all of this on exact synthetic readings.

Frames of ahrs' Madgwick (``ahrs/filters/madgwick.py``, ``updateMARG``, the
gradient-descent filter of Madgwick et al. 2011, default MARG gain 0.041, no
gyro-bias state): the same ``q_W_S`` convention; its objective drives
``a / |a|`` to ``R^T e_z`` (z up) and the field to ``R^T (b_x, 0, b_z)``
(horizontal field along +x). Its world W is magnetic north, magnetic west,
up: ``x_W = (cos D, sin D, 0)``, ``y_W = (sin D, -cos D, 0)``, ``z_W = (0, 0, -1)``
in NED. It starts from the same TRIAD attitude, turned from M to W
(``q_W_M``: -90 deg about up). ``test_madgwick_converts_a_known_constant_attitude_to_q_ned_frd``
checks it.

Without the magnetometer (``use_mag=False``, ``vaa evaluate --no-mag``) the
filters run ``updateIMU`` on the gyro and accelerometer alone and start from
``ahrs.common.orientation.acc2q`` (roll and pitch of the specific force, yaw
0): the tilt is observable, the heading is not (it is the gyro integral from
an arbitrary start), so tables do not score their yaw.

The declination of a flight bag (:func:`bag_declination_deg`) is the log's
own declination parameter (``vaa.import.mag_declination_rad`` in the import
metadata), else the World Magnetic Model (pygeomag) at the first
``/uav/gps/fix`` with a fix, on the flight's date (``vaa.import.utc_start_s``)
or, without one, at 2025.0 (the secular change is about 0.1 deg per year),
else the simulator's site for a bag with ``/sim/truth``, else 0.
"""

from __future__ import annotations

import dataclasses
import math
import time
from pathlib import Path

import numpy as np
import transforms3d.quaternions as t3q
from ahrs.common.orientation import acc2q, am2q
from ahrs.filters import Madgwick, Mahony

from vaa_tools.evaluate import (
    Estimates,
    EvaluationError,
    quat_multiply,
    quat_normalize,
    read_messages,
)

IMU_TOPIC = '/uav/imu'
MAG_TOPIC = '/uav/mag'
GPS_FIX_TOPIC = '/uav/gps/fix'
TRUTH_TOPIC = '/sim/truth'
#: Import metadata key of the log's declination parameter [rad] (docs/REAL_FLIGHTS.md).
DECLINATION_KEY = 'vaa.import.mag_declination_rad'
#: Import metadata key of the flight's UTC start [s since the Unix epoch], when the log has it.
UTC_START_KEY = 'vaa.import.utc_start_s'

#: ahrs' defaults, the gains of the original article (Mahony et al. 2008).
DEFAULT_K_P = 1.0   # [rad/s] proportional gain on the vector-measurement error
DEFAULT_K_I = 0.3   # [rad/s^2] integral (gyro bias) gain


def _default_declination_deg() -> float:
    """Declination [deg, east positive] of the simulator's default site (Canberra)."""
    from vaa_sim.params import MagParams

    north, east, _ = MagParams().field_ned
    return math.degrees(math.atan2(east, north))


#: Magnetic declination of the simulated site [deg], east positive (about +12.5).
DEFAULT_DECLINATION_DEG = _default_declination_deg()

#: FRD -> FLU (and back): 180 deg about x.
Q_FLU_FRD = np.array([0.0, 1.0, 0.0, 0.0])


@dataclasses.dataclass(frozen=True)
class ImuMagSamples:
    """IMU samples with the latest magnetometer sample held for each.

    Attributes:
        stamp_ns: IMU header stamps [ns since the Unix epoch], ``(N,)`` int64.
        gyro_flu: Angular rate [rad/s] FLU, ``(N, 3)``.
        accel_flu: Specific force [m/s^2] FLU, ``(N, 3)``.
        mag_flu: Latest magnetic field at or before the IMU stamp [T] FLU, ``(N, 3)``;
            NaN before the first magnetometer sample.
    """

    stamp_ns: np.ndarray
    gyro_flu: np.ndarray
    accel_flu: np.ndarray
    mag_flu: np.ndarray


def load_imu_mag(bag_dir: str | Path, imu_topic: str = IMU_TOPIC,
                 mag_topic: str | None = MAG_TOPIC) -> ImuMagSamples:
    """Read the IMU and magnetometer of a bag, holding the latest mag sample per IMU sample.

    Args:
        bag_dir: A bag with sensor_msgs/Imu and sensor_msgs/MagneticField topics.
        imu_topic: The IMU topic.
        mag_topic: The magnetometer topic; ``None``: not read (``mag_flu`` all NaN).

    Returns:
        The samples, by IMU header stamp.

    Raises:
        vaa_tools.evaluate.EvaluationError: If the bag or a topic is missing.
    """
    imu = read_messages(bag_dir, imu_topic, 'sensor_msgs/msg/Imu')
    stamp_ns = np.array([s for s, _ in imu], dtype=np.int64)
    gyro = np.array([(m.angular_velocity.x, m.angular_velocity.y, m.angular_velocity.z)
                     for _, m in imu], dtype=float)
    accel = np.array([(m.linear_acceleration.x, m.linear_acceleration.y,
                       m.linear_acceleration.z) for _, m in imu], dtype=float)
    if mag_topic is None:
        return ImuMagSamples(stamp_ns, gyro, accel, np.full(gyro.shape, np.nan))
    mag = read_messages(bag_dir, mag_topic, 'sensor_msgs/msg/MagneticField')
    mag_stamp = np.array([s for s, _ in mag], dtype=np.int64)
    field = np.array([(m.magnetic_field.x, m.magnetic_field.y, m.magnetic_field.z)
                      for _, m in mag], dtype=float)
    idx = np.searchsorted(mag_stamp, stamp_ns, side='right') - 1
    held = np.where((idx >= 0)[:, None], field[np.clip(idx, 0, None)], np.nan)
    return ImuMagSamples(stamp_ns, gyro, accel, held)


def q_ned_m(declination_rad: float) -> np.ndarray:
    """``q_ned_M``: ahrs' Mahony world frame M (magnetic east, magnetic north, up) -> NED.

    Args:
        declination_rad: Magnetic declination [rad], east positive.

    Returns:
        The unit quaternion ``(w, x, y, z)``.
    """
    s, c = math.sin(declination_rad), math.cos(declination_rad)
    r_ned_m = np.array([[-s, c, 0.0],
                        [c, s, 0.0],
                        [0.0, 0.0, -1.0]])
    return quat_normalize(t3q.mat2quat(r_ned_m))


def mahony_to_q_ned_frd(q_m_flu: np.ndarray, declination_rad: float) -> np.ndarray:
    """Convert ahrs Mahony outputs ``q_M_flu`` ``(N, 4)`` to ``q_ned_frd`` (w >= 0).

    Args:
        q_m_flu: Mahony quaternions ``(..., 4)``, ``(w, x, y, z)``, fed FLU vectors.
        declination_rad: Magnetic declination [rad], east positive.

    Returns:
        ``q_ned_frd = q_ned_M q_M_flu q_flu_frd``, ``(..., 4)``, sign chosen so w >= 0.
    """
    q = quat_multiply(quat_multiply(q_ned_m(declination_rad), q_m_flu), Q_FLU_FRD)
    return np.where(q[..., :1] < 0.0, -q, q)


def q_ned_w_madgwick(declination_rad: float) -> np.ndarray:
    """``q_ned_W``: ahrs' Madgwick world W (magnetic north, magnetic west, up) -> NED."""
    s, c = math.sin(declination_rad), math.cos(declination_rad)
    r_ned_w = np.array([[c, s, 0.0],
                        [s, -c, 0.0],
                        [0.0, 0.0, -1.0]])
    return quat_normalize(t3q.mat2quat(r_ned_w))


#: Mahony's M (magnetic east, north, up) -> Madgwick's W (magnetic north, west, up).
Q_W_M = quat_normalize(t3q.mat2quat(np.array([[0.0, 1.0, 0.0],
                                               [-1.0, 0.0, 0.0],
                                               [0.0, 0.0, 1.0]])))

#: ahrs' default Madgwick MARG gain (Madgwick et al. 2011).
DEFAULT_MADGWICK_GAIN = 0.041


def _imu_only_start(acc: np.ndarray, mag: np.ndarray) -> np.ndarray:
    """Roll and pitch of the specific force, yaw 0 (no magnetometer): ``acc2q``."""
    return quat_normalize(np.asarray(acc2q(acc), dtype=float))


def _imu_only(update):
    """``updateIMU(q, gyr, acc, dt)`` called as the loop calls ``updateMARG``."""
    return lambda q, gyr, acc, mag, dt: update(q, gyr, acc, dt=dt)


def madgwick_filter(samples: ImuMagSamples, gain: float = DEFAULT_MADGWICK_GAIN,
                    declination_deg: float = DEFAULT_DECLINATION_DEG,
                    use_mag: bool = True) -> tuple[Estimates, float]:
    """Run ``ahrs.filters.Madgwick.updateMARG`` like :func:`mahony_filter` (no gyro bias).

    With ``use_mag=False``, ``updateIMU`` from an ``acc2q`` start (heading arbitrary).

    Returns:
        ``(estimates, us_per_update)``: per IMU stamp ``q_ned_frd``, other fields NaN.
    """
    rate = _rate(samples)
    filt = Madgwick(frequency=rate, gain=gain)

    def start(acc, mag):
        q_m = np.asarray(am2q(acc, mag, frame='ENU'), dtype=float)
        return quat_normalize(quat_multiply(Q_W_M, q_m))

    if use_mag:
        q_w_flu, _, initialized, us = _run(samples, start, filt.updateMARG, lambda: None)
    else:
        q_w_flu, _, initialized, us = _run(samples, _imu_only_start,
                                           _imu_only(filt.updateIMU), lambda: None, False)
    q = quat_multiply(quat_multiply(q_ned_w_madgwick(math.radians(declination_deg)), q_w_flu),
                      Q_FLU_FRD)
    q = np.where(q[..., :1] < 0.0, -q, q)
    return _estimates(samples, q, np.full((len(q), 3), np.nan), initialized), us


def _rate(samples: ImuMagSamples) -> float:
    dts = np.diff(samples.stamp_ns) * 1e-9
    return 1.0 / float(np.median(dts)) if dts.size else 200.0


def _run(samples: ImuMagSamples, start, update, bias, use_mag: bool = True
         ) -> tuple[np.ndarray, np.ndarray, np.ndarray, float]:
    """The shared loop: start at the first finite sample, hold through bad ones, time updates.

    Without ``use_mag`` the magnetometer is not read (its NaN does not hold the filter).
    """
    n = len(samples.stamp_ns)
    mag_ut = samples.mag_flu * 1e6
    finite = (np.isfinite(samples.gyro_flu).all(axis=1)
              & np.isfinite(samples.accel_flu).all(axis=1))
    if use_mag:
        finite &= np.isfinite(mag_ut).all(axis=1)
    q_out = np.full((n, 4), np.nan)
    bias_out = np.full((n, 3), np.nan)
    initialized = np.zeros(n, dtype=bool)
    q = None
    last_ns = 0
    spent, calls = 0.0, 0
    for k in range(n):
        if q is None:
            if not finite[k]:
                continue
            q = start(samples.accel_flu[k], mag_ut[k])
            last_ns = int(samples.stamp_ns[k])
        elif finite[k] and samples.stamp_ns[k] > last_ns:
            dt = (int(samples.stamp_ns[k]) - last_ns) * 1e-9
            gyr, acc, mag = samples.gyro_flu[k], samples.accel_flu[k], mag_ut[k]
            t0 = time.perf_counter()
            q = update(q, gyr, acc, mag, dt=dt)
            spent += time.perf_counter() - t0
            calls += 1
            last_ns = int(samples.stamp_ns[k])
        q_out[k] = q
        b = bias()
        if b is not None:
            bias_out[k] = b
        initialized[k] = True
    return q_out, bias_out, initialized, (1e6 * spent / calls if calls else math.nan)


def _estimates(samples: ImuMagSamples, q_ned_frd: np.ndarray, gyro_bias_frd: np.ndarray,
               initialized: np.ndarray) -> Estimates:
    n = len(samples.stamp_ns)
    nan3 = np.full((n, 3), np.nan)
    nan4 = np.full((n, 4), np.nan)
    return Estimates(
        stamp_ns=samples.stamp_ns.copy(), t=samples.stamp_ns * 1e-9, q_ned_frd=q_ned_frd,
        q_body_filter=nan4, q_inertial_filter=nan4.copy(), velocity_body_frd=nan3,
        velocity_world_ned=nan3.copy(), wind_ned=nan3.copy(), gyro_bias=gyro_bias_frd,
        accel_bias=nan3.copy(), initialized=initialized, inertial_aiding=np.zeros(n, dtype=bool),
        drag_coefficient=np.full(n, np.nan))


def mahony_filter(samples: ImuMagSamples, k_p: float = DEFAULT_K_P, k_i: float = DEFAULT_K_I,
                  declination_deg: float = DEFAULT_DECLINATION_DEG,
                  use_mag: bool = True) -> tuple[Estimates, float]:
    """Run ``ahrs.filters.Mahony.updateMARG`` over IMU + held magnetometer samples.

    The filter starts (``am2q`` TRIAD) at the first sample with a finite IMU
    and magnetometer reading; earlier samples are not initialised. A sample
    with a non-finite value (an ``imu_nan`` fault) or a non-increasing stamp
    keeps the previous attitude. ``dt`` is the stamp difference.

    Args:
        samples: The IMU and magnetometer samples (FLU).
        k_p: Proportional gain [rad/s].
        k_i: Integral gain [rad/s^2].
        declination_deg: Magnetic declination [deg], east positive, to turn
            the filter's magnetic north into true north.
        use_mag: ``False``: ``updateIMU`` on the gyro and accelerometer only,
            from an ``acc2q`` start (yaw 0 in the filter's frame: the heading
            is arbitrary); the magnetometer is not read.

    Returns:
        ``(estimates, us_per_update)``: per IMU stamp ``q_ned_frd`` and the
        gyro bias (FRD), other fields NaN; and the mean wall time of one
        update call [us] (``time.perf_counter`` around the calls only).
    """
    filt = Mahony(frequency=_rate(samples), k_P=k_p, k_I=k_i)

    def start(acc, mag):
        return np.asarray(am2q(acc, mag, frame='ENU'), dtype=float)

    if use_mag:
        q_out, bias_flu, initialized, us = _run(samples, start, filt.updateMARG,
                                                lambda: filt.b)
    else:
        q_out, bias_flu, initialized, us = _run(samples, _imu_only_start,
                                                _imu_only(filt.updateIMU), lambda: filt.b, False)
    q_ned_frd = mahony_to_q_ned_frd(q_out, math.radians(declination_deg))
    return _estimates(samples, q_ned_frd, bias_flu * np.array([1.0, -1.0, -1.0]),
                      initialized), us


def run_mahony(bag_dir: str | Path, k_p: float = DEFAULT_K_P, k_i: float = DEFAULT_K_I,
               declination_deg: float = DEFAULT_DECLINATION_DEG,
               use_mag: bool = True) -> tuple[Estimates, float]:
    """Run the Mahony baseline on the IMU and magnetometer of a bag.

    Args:
        bag_dir: A bag with ``/uav/imu`` and ``/uav/mag`` (e.g. from ``vaa sim``).
        k_p: Proportional gain [rad/s].
        k_i: Integral gain [rad/s^2].
        declination_deg: Magnetic declination [deg], east positive.
        use_mag: ``False``: the IMU alone (``/uav/mag`` is not read).

    Returns:
        ``(estimates, us_per_update)`` as :func:`mahony_filter`.

    Raises:
        vaa_tools.evaluate.EvaluationError: If the bag or a topic is missing.
    """
    samples = load_imu_mag(bag_dir, mag_topic=MAG_TOPIC if use_mag else None)
    return mahony_filter(samples, k_p, k_i, declination_deg, use_mag)


def run_madgwick(bag_dir: str | Path, gain: float = DEFAULT_MADGWICK_GAIN,
                 declination_deg: float = DEFAULT_DECLINATION_DEG,
                 use_mag: bool = True) -> tuple[Estimates, float]:
    """Run the Madgwick baseline on the IMU and magnetometer of a bag (see :func:`run_mahony`)."""
    samples = load_imu_mag(bag_dir, mag_topic=MAG_TOPIC if use_mag else None)
    return madgwick_filter(samples, gain, declination_deg, use_mag)


def bag_declination_deg(bag_dir: str | Path) -> tuple[float, str]:
    """The magnetic declination [deg, east positive] of a flight bag's site, and its source.

    In this order: the log's declination parameter (import metadata
    ``vaa.import.mag_declination_rad``); the World Magnetic Model at the first
    ``/uav/gps/fix`` with a fix (status >= 0), on the date of
    ``vaa.import.utc_start_s`` or else at 2025.0; the simulator's site for a
    bag with ``/sim/truth``; else 0 (said so).

    Args:
        bag_dir: The bag directory.

    Returns:
        ``(declination_deg, source)``, the source a short phrase for tables.

    Raises:
        vaa_tools.evaluate.EvaluationError: If the bag's metadata cannot be read.
    """
    from vaa_bag import BagError, read_metadata
    from vaa_estimator.declination import flight_year

    try:
        info = read_metadata(bag_dir)
    except BagError as exc:
        raise EvaluationError(str(exc)) from None
    custom = info.get('custom_data') or {}
    if DECLINATION_KEY in custom:
        try:
            value = math.degrees(float(custom[DECLINATION_KEY]))
        except ValueError:
            raise EvaluationError(f'{bag_dir}: metadata {DECLINATION_KEY} is not a number: '
                                  f'{custom[DECLINATION_KEY]!r}') from None
        return value, 'the log\'s declination parameter'
    topics = {t['topic_metadata']['name'] for t in info.get('topics_with_message_count', [])}
    if GPS_FIX_TOPIC in topics:
        for _, fix in read_messages(bag_dir, GPS_FIX_TOPIC, 'sensor_msgs/msg/NavSatFix'):
            if fix.status.status >= 0 and math.isfinite(fix.latitude + fix.longitude):
                year = flight_year(custom.get(UTC_START_KEY))
                alt = fix.altitude if math.isfinite(fix.altitude) else 0.0
                return wmm_declination_deg(fix.latitude, fix.longitude, alt, year), (
                    f'WMM at the first fix ({fix.latitude:.5f}, {fix.longitude:.5f}), '
                    f'{year:.1f}')
    if TRUTH_TOPIC in topics:
        return DEFAULT_DECLINATION_DEG, 'the simulated site'
    return 0.0, 'unknown (no declination parameter, no GPS fix): 0 used'


def wmm_declination_deg(latitude_deg: float, longitude_deg: float, altitude_m: float,
                        year: float) -> float:
    """Declination [deg, east positive] of the World Magnetic Model on a decimal year.

    The estimator's own (vaa_estimator.declination), so that the baselines and
    the replay refer their headings to the same north.
    """
    from vaa_estimator.declination import declination_rad

    return math.degrees(declination_rad(latitude_deg, longitude_deg, altitude_m, year))
