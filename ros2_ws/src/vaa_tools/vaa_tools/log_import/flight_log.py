"""A flight log in memory, whichever autopilot wrote it: numpy arrays in NED/FRD and SI units.

Pure: numpy and the standard library only, no ROS, no file access. The
readers (:mod:`.ulog` for PX4, :mod:`.dataflash` for ArduPilot) fill a
:class:`FlightLog`; :func:`window` cuts it in time, :func:`checked` applies
the rate rules, and :mod:`.ros_bag_out` writes it as a bag.

Conventions (docs/FRAMES.md): world NED, body FRD, quaternions numpy
``(w, x, y, z)`` rotating FRD into NED (``q_ned_frd``). Time ``t_s`` is the
autopilot's boot time [s] as logged (the sample time where the log has
one), one float64 array per stream, sorted.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

FloatArray = NDArray[np.float64]
IntArray = NDArray[np.int64]
BoolArray = NDArray[np.bool_]

#: Gauss -> tesla (PX4 logs gauss).
TESLA_PER_GAUSS = 1e-4
#: Milligauss -> tesla (ArduPilot MAG logs milligauss).
TESLA_PER_MILLIGAUSS = 1e-7
#: GNSS fix type of a 3-D fix (PX4 ``fix_type``, ArduPilot GPS ``Status``).
FIX_3D = 3

#: Slowest usable rate of each stream [Hz]; the IMU below it is an error, the others are skipped.
MIN_RATE_HZ: dict[str, float] = {'imu': 50.0, 'mag': 1.0, 'gps': 1.0}
#: A stream logged at a nominal rate still counts as that rate within this fraction (the
#: loggers' clock jitter: ArduCopter's 50 Hz IMU measures 49.94 Hz).
RATE_TOLERANCE = 0.02


class LogImportError(ValueError):
    """The log cannot be imported; the message is one line naming the reason."""


@dataclass(frozen=True)
class Series:
    """A time series: ``t_s`` [s boot] and per-sample arrays of the same length."""

    t_s: FloatArray
    source: str        # where it came from in the log, e.g. 'sensor_combined' or 'IMU[0]'

    def __len__(self) -> int:
        """Number of samples."""
        return int(self.t_s.shape[0])

    def select(self, keep: BoolArray | IntArray) -> Series:
        """The samples picked by a boolean mask or an index array (same type)."""
        changes = {f.name: getattr(self, f.name)[keep] for f in dataclasses.fields(self)
                   if isinstance(getattr(self, f.name), np.ndarray)}
        return dataclasses.replace(self, **changes)

    def ordered(self) -> Series:
        """The samples sorted by time (stable), non-finite times dropped."""
        finite = np.isfinite(self.t_s)
        series = self if finite.all() else self.select(finite)
        if len(series) < 2 or bool(np.all(np.diff(series.t_s) >= 0.0)):
            return series
        return series.select(np.argsort(series.t_s, kind='stable'))


@dataclass(frozen=True)
class Imu(Series):
    """Rate gyro [rad/s, FRD] and specific force [m/s^2, FRD: about -9.81 on z level and still]."""

    gyro_frd: FloatArray
    accel_frd: FloatArray


@dataclass(frozen=True)
class Mag(Series):
    """Magnetic field [T, FRD], calibrated as the autopilot logged it."""

    field_frd: FloatArray


@dataclass(frozen=True)
class Gps(Series):
    """GNSS receiver output.

    ``v_ned`` [m/s] ground velocity; ``speed_accuracy`` [m/s, 1 sigma, NaN
    unknown]; ``lat_deg``, ``lon_deg`` [deg], ``alt_m`` [m, as logged: AMSL];
    ``eph``, ``epv`` [m, 1 sigma, NaN unknown]; ``fix_type`` (0-1 none, 2 2-D,
    3 3-D, >3 better); ``velocity_valid`` (the receiver's velocity flag).
    """

    v_ned: FloatArray
    speed_accuracy: FloatArray
    lat_deg: FloatArray
    lon_deg: FloatArray
    alt_m: FloatArray
    eph: FloatArray
    epv: FloatArray
    fix_type: IntArray
    velocity_valid: BoolArray

    @property
    def velocity_usable(self) -> BoolArray:
        """Samples whose velocity may be used: 3-D fix, valid flag, finite."""
        return ((self.fix_type >= FIX_3D) & self.velocity_valid
                & np.all(np.isfinite(self.v_ned), axis=1))


@dataclass(frozen=True)
class Esc(Series):
    """Motor currents [A] and speeds [rev/min] of motors 0-3, battery voltage [V].

    ``kind`` is ``'esc'`` (per-ESC telemetry) or ``'battery'`` (the battery
    current / 4 on each motor, no rpm).
    """

    current_a: FloatArray
    rpm: FloatArray
    voltage_v: FloatArray
    kind: str = 'esc'


@dataclass(frozen=True)
class Pose(Series):
    """Motion-capture pose: ``position_ned`` [m], ``q_ned_frd`` (w, x, y, z)."""

    position_ned: FloatArray
    q_ned_frd: FloatArray


@dataclass(frozen=True)
class Reference(Series):
    """The autopilot's own estimate (a reference, never an input).

    ``q_ned_frd`` (w, x, y, z); ``position_ned`` [m]; ``v_ned`` [m/s, ground];
    ``omega_frd`` [rad/s, 0 when the log has no rate].
    """

    q_ned_frd: FloatArray
    position_ned: FloatArray
    v_ned: FloatArray
    omega_frd: FloatArray


#: The optional streams of a FlightLog, by attribute name.
OPTIONAL_STREAMS = ('mag', 'gps', 'esc', 'mocap', 'reference')


@dataclass(frozen=True)
class FlightLog:
    """Everything the import takes from one log.

    ``gps_delay_s`` [s] the receiver delay the autopilot assumed, and
    ``mag_declination_rad`` [rad, east positive] the declination it used,
    each ``None`` when the log does not say; ``utc_offset_s`` [s] UTC (Unix
    time) minus boot time, from the GNSS time, ``None`` without it.
    ``reference_resets`` are the instants [s, boot time] where the autopilot's
    estimate jumped by itself (EKF2's yaw alignments in flight and changes of
    its primary instance) with the size of each jump [deg]: the reference was
    off by about that much before it (docs/REAL_FLIGHTS.md).
    ``notes`` are warnings for the user (one line each).
    """

    autopilot: str                     # 'px4' or 'ardupilot'
    firmware: str
    hardware: str
    imu: Imu
    mag: Mag | None = None
    gps: Gps | None = None
    esc: Esc | None = None
    mocap: Pose | None = None
    reference: Reference | None = None
    gps_delay_s: float | None = None
    mag_declination_rad: float | None = None
    utc_offset_s: float | None = None
    reference_resets: tuple[tuple[float, float], ...] = ()
    notes: tuple[str, ...] = ()

    def streams(self) -> dict[str, Series]:
        """The present streams by name (``imu`` first)."""
        out: dict[str, Series] = {'imu': self.imu}
        for name in OPTIONAL_STREAMS:
            series = getattr(self, name)
            if series is not None:
                out[name] = series
        return out

    @property
    def start_s(self) -> float:
        """Boot time [s] of the log's first sample (over every imported stream)."""
        firsts = [float(s.t_s[0]) for s in self.streams().values() if len(s)]
        return min(firsts) if firsts else 0.0

    def with_note(self, note: str) -> FlightLog:
        """A copy with one more warning."""
        return dataclasses.replace(self, notes=(*self.notes, note))


def rate_hz(t_s: FloatArray) -> float:
    """The logged rate [Hz] of sorted stamps: 1 / the median interval (gaps do not count).

    0 for fewer than two samples or no positive interval.
    """
    if t_s.shape[0] < 2:
        return 0.0
    dt = np.diff(t_s)
    dt = dt[dt > 0.0]
    return 1.0 / float(np.median(dt)) if dt.size else 0.0


def too_slow(name: str, rate: float) -> bool:
    """Whether stream ``name`` at ``rate`` [Hz] is below ``MIN_RATE_HZ`` (with the tolerance)."""
    return rate < MIN_RATE_HZ[name] * (1.0 - RATE_TOLERANCE)


def window(log: FlightLog, start: float | None, end: float | None) -> FlightLog:
    """Keep the samples between ``start`` and ``end`` [s since the log's first sample].

    Args:
        log: The whole log.
        start: Seconds after :attr:`FlightLog.start_s` (``None``: from the start).
        end: Seconds after :attr:`FlightLog.start_s` (``None``: to the end).

    Raises:
        LogImportError: A negative start, an end not after the start, or no
            IMU sample inside the window.
    """
    if start is None and end is None:
        return log
    lo = 0.0 if start is None else float(start)
    hi = np.inf if end is None else float(end)
    if not np.isfinite(lo) or lo < 0.0:
        raise LogImportError(f'--start must be >= 0 s, got {start}')
    if hi <= lo:
        raise LogImportError(f'--end ({end} s) must be after --start ({lo:g} s)')
    t0 = log.start_s
    changes: dict[str, Series | None] = {}
    for name, series in log.streams().items():
        keep = (series.t_s >= t0 + lo) & (series.t_s <= t0 + hi)
        changes[name] = series.select(keep) if keep.any() else None
    if changes['imu'] is None:
        last = float(log.imu.t_s[-1] - t0) if len(log.imu) else 0.0
        raise LogImportError(f'no IMU sample between {lo:g} s and {hi:g} s (the IMU ends at '
                             f'{last:.1f} s)')
    return dataclasses.replace(log, **changes)


def checked(log: FlightLog) -> FlightLog:
    """Apply the rate rules: a too-slow IMU is an error, a too-slow mag or GPS is skipped.

    A magnetometer that reads exactly 0 throughout (no compass) is skipped too.

    Raises:
        LogImportError: The IMU has fewer than two samples or is slower than
            ``MIN_RATE_HZ['imu']``.
    """
    imu_rate = rate_hz(log.imu.t_s)
    if len(log.imu) < 2:
        raise LogImportError(f'the IMU ({log.imu.source}) has {len(log.imu)} sample(s): '
                             'nothing to replay')
    if too_slow('imu', imu_rate):
        raise LogImportError(f'the IMU ({log.imu.source}) is logged at {imu_rate:.1f} Hz, '
                             f'below the {MIN_RATE_HZ["imu"]:.0f} Hz an attitude estimate needs')
    out = log
    if out.mag is not None and not np.any(out.mag.field_frd):
        out = dataclasses.replace(out, mag=None).with_note(
            f'mag ({out.mag.source}) reads 0 throughout (no compass): skipped')
    for name in ('mag', 'gps'):
        series = getattr(out, name)
        if series is None:
            continue
        rate = rate_hz(series.t_s)
        if too_slow(name, rate):
            out = dataclasses.replace(out, **{name: None}).with_note(
                f'{name} ({series.source}) logged at {rate:.2f} Hz, below '
                f'{MIN_RATE_HZ[name]:.0f} Hz: skipped')
    if out.gps is None:
        if out.mocap is None:
            out = out.with_note('no GPS: the replay will be attitude-only')
        else:
            out = out.with_note('no GPS (the replay can use the motion capture)')
    elif not out.gps.velocity_usable.any():
        out = out.with_note(f'GPS ({out.gps.source}) never has a 3-D fix with a valid velocity: '
                            'no /uav/gps/velocity, the replay will be attitude-only')
    return out


def interp_columns(t_to: FloatArray, t_from: FloatArray, values: FloatArray) -> FloatArray:
    """Linear interpolation of each column of ``values`` (rows at ``t_from``) at ``t_to``.

    Outside ``t_from`` the first or last row is held (numpy.interp).
    """
    values = np.asarray(values, dtype=np.float64)
    if values.ndim == 1:
        return np.interp(t_to, t_from, values)
    return np.column_stack([np.interp(t_to, t_from, values[:, i])
                            for i in range(values.shape[1])])


def hold_columns(t_to: FloatArray, t_from: FloatArray, values: FloatArray) -> FloatArray:
    """The last row of ``values`` at or before each ``t_to`` (the first row before it starts)."""
    index = np.searchsorted(t_from, t_to, side='right') - 1
    return np.asarray(values)[np.clip(index, 0, len(t_from) - 1)]


def normalized_quaternions(q: FloatArray) -> tuple[FloatArray, BoolArray]:
    """Unit quaternions (rows, w x y z) and the mask of the usable rows (finite, norm > 0)."""
    q = np.asarray(q, dtype=np.float64)
    norm = np.linalg.norm(q, axis=1)
    ok = np.isfinite(norm) & (norm > 1e-6)
    out = np.zeros_like(q)
    out[ok] = q[ok] / norm[ok, None]
    return out, ok
