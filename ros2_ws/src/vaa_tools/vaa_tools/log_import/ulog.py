"""PX4 ULog -> :class:`~.flight_log.FlightLog`, with pyulog (PX4's own reader).

Topics, PX4 v1.8 to v1.15 (field names changed between versions; each
alternative is tried in turn and a topic without any of them is skipped
with a warning naming the fields, or, for the IMU, refused):

* IMU: ``sensor_combined`` (``gyro_rad``, ``accelerometer_m_s2`` at
  ``timestamp + accelerometer_timestamp_relative``: calibrated, body FRD), or
  instance 0 of ``sensor_gyro`` / ``sensor_accel`` (``x, y, z``) when those
  are logged at least 1.5 times faster and ``SENS_BOARD_ROT`` is 0 (they are
  the drivers' samples, before the board rotation).
* Magnetometer: ``vehicle_magnetometer`` (``magnetometer_ga``), else
  ``sensor_mag`` instance 0 (``x, y, z``), else ``sensor_combined.magnetometer_ga``
  (v1.7 and older); gauss -> tesla.
* GNSS: ``vehicle_gps_position``, else ``sensor_gps`` instance 0: NED
  velocity, ``s_variance_m_s`` (a standard deviation despite its name),
  ``lat``/``lon`` [1e-7 deg] and ``alt`` [mm] (to v1.13) or ``latitude_deg``,
  ``longitude_deg``, ``altitude_msl_m`` (v1.14 on), ``eph``, ``epv``,
  ``fix_type``, ``vel_ned_valid``; ``time_utc_usec`` gives the UTC offset.
* ESC: ``esc_status`` (``esc[i].esc_current``, ``esc_rpm``, ``esc_voltage``),
  else ``battery_status`` instance 0 (``current_a`` / 4 per motor).
* Reference: ``vehicle_attitude.q`` with ``vehicle_local_position``
  (``x, y, z, vx, vy, vz``) and ``vehicle_angular_velocity.xyz`` (or the
  older ``vehicle_attitude`` ``rollspeed, pitchspeed, yawspeed``) at the
  attitude's stamps.
* Motion capture: ``vehicle_mocap_odometry``, else ``vehicle_visual_odometry``
  (``local_frame`` + ``x, y, z`` to v1.13, ``pose_frame`` + ``position`` from
  v1.14), NED frames only.
* Parameters: ``EKF2_GPS_DELAY`` [ms]; ``EKF2_MAG_DECL`` [deg] when
  ``EKF2_DECL_TYPE`` bit 0 (use the World Magnetic Model) is clear, that is
  when EKF2 used the parameter itself.

Stamps: ``timestamp_sample`` where the topic has it, else ``timestamp`` [us].
"""

from __future__ import annotations

import contextlib
import io
import math
import struct
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np

from vaa_tools.log_import.flight_log import (
    TESLA_PER_GAUSS,
    Esc,
    FlightLog,
    FloatArray,
    Gps,
    Imu,
    LogImportError,
    Mag,
    Pose,
    Reference,
    hold_columns,
    interp_columns,
    normalized_quaternions,
    rate_hz,
)

MAGIC = b'ULog\x01\x12\x35'
HEADER_SIZE = 16
#: The topics the import reads (pyulog skips the others' data).
TOPICS = ('sensor_combined', 'sensor_accel', 'sensor_gyro', 'vehicle_magnetometer', 'sensor_mag',
          'vehicle_gps_position', 'sensor_gps', 'esc_status', 'battery_status',
          'vehicle_attitude', 'vehicle_local_position', 'vehicle_angular_velocity',
          'vehicle_mocap_odometry', 'vehicle_visual_odometry', 'estimator_selector_status')
#: ``accelerometer_timestamp_relative`` of sensor_combined when the accelerometer had no sample.
RELATIVE_TIMESTAMP_INVALID = 2147483647
#: sensor_accel/sensor_gyro replace sensor_combined when this much faster.
RAW_IMU_FACTOR = 1.5


class _Topic:
    """One logged topic instance: its fields as numpy arrays, looked up by alternative names."""

    def __init__(self, name: str, data: dict[str, np.ndarray]):
        self.name = name
        self.data = data

    def __len__(self) -> int:
        return len(self.data['timestamp'])

    def has(self, *names: str) -> bool:
        return all(n in self.data for n in names)

    def first(self, *names: str) -> FloatArray | None:
        """The first of ``names`` that is logged, as float64, or None."""
        for name in names:
            if name in self.data:
                return self.data[name].astype(np.float64)
        return None

    def need(self, *names: str) -> FloatArray:
        """The first of ``names`` that is logged; :class:`_MissingFieldError` if none is."""
        value = self.first(*names)
        if value is None:
            raise _MissingFieldError(f'{self.name} has no {" / ".join(names)}')
        return value

    def vector(self, *prefixes: str, size: int = 3) -> FloatArray:
        """Columns ``p[0]..p[size-1]`` (or ``p_x``-style scalars given as a tuple of names)."""
        for prefix in prefixes:
            names = [f'{prefix}[{i}]' for i in range(size)]
            if self.has(*names):
                return np.column_stack([self.data[n].astype(np.float64) for n in names])
        raise _MissingFieldError(f'{self.name} has no {" / ".join(p + "[]" for p in prefixes)}')

    def scalars(self, *names: str) -> FloatArray:
        """Columns of the named scalar fields (e.g. ``x, y, z``)."""
        missing = [n for n in names if n not in self.data]
        if missing:
            raise _MissingFieldError(f'{self.name} has no {", ".join(missing)}')
        return np.column_stack([self.data[n].astype(np.float64) for n in names])

    def stamps(self) -> FloatArray:
        """``timestamp_sample`` where logged and non-zero, else ``timestamp``, in seconds."""
        t = self.data['timestamp'].astype(np.float64)
        sample = self.data.get('timestamp_sample')
        if sample is not None:
            sample = sample.astype(np.float64)
            t = np.where(sample > 0.0, sample, t)
        return t * 1e-6


class _MissingFieldError(Exception):
    """A topic lacks the fields the import needs (a PX4 version it does not know)."""


def read_ulog(path: str | Path, progress: Callable[[float], None] | None = None) -> FlightLog:
    """Read a PX4 ULog file.

    Args:
        path: The ``.ulg`` file.
        progress: Called with the fraction read (0-1) while parsing.

    Returns:
        The flight log (not yet windowed or rate-checked: see
        :func:`~.flight_log.window` and :func:`~.flight_log.checked`).

    Raises:
        LogImportError: Not a ULog, truncated before its data, no IMU, or an
            IMU topic without the fields this import knows.
    """
    from pyulog import ULog
    from pyulog.core import ULogException

    raw = _read_checked(Path(path))
    stream = io.BytesIO(raw) if progress is None else _ProgressReader(raw, progress)
    chatter = io.StringIO()      # pyulog prints its warnings; they become notes here
    try:
        with contextlib.redirect_stdout(chatter):
            ulog = ULog(stream, list(TOPICS), disable_str_exceptions=True)
    except ULogException as exc:
        raise LogImportError(f'{Path(path).name}: not a readable ULog ({exc})') from None
    except (struct.error, ValueError, IndexError, KeyError, UnicodeDecodeError) as exc:
        raise LogImportError(f'{Path(path).name}: corrupt ULog ({type(exc).__name__}: {exc})'
                             ) from None
    return flight_log_of(ulog, len(raw), chatter.getvalue())


def _read_checked(path: Path) -> bytes:
    try:
        raw = path.read_bytes()
    except OSError as exc:
        raise LogImportError(f'cannot read {path}: {exc.strerror}') from None
    if len(raw) < HEADER_SIZE:
        if raw[:len(MAGIC)] == MAGIC[:len(raw)] and raw:
            raise LogImportError(f'{path.name}: truncated ULog ({len(raw)} bytes, shorter than '
                                 'its 16-byte header)')
        raise LogImportError(f'{path.name}: not a ULog file ({len(raw)} bytes, no ULog header)')
    if raw[:len(MAGIC)] != MAGIC:
        raise LogImportError(f'{path.name}: not a ULog file (it does not start with the ULog '
                             'magic bytes "ULog" 01 12 35)')
    return raw


class _ProgressReader(io.BytesIO):
    """The file's bytes for pyulog, reporting the position every 1/100 of the file."""

    def __init__(self, raw: bytes, progress: Callable[[float], None]):
        super().__init__(raw)
        self._progress = progress
        self._size = max(len(raw), 1)
        self._step = max(len(raw) // 100, 1 << 16)
        self._next = self._step

    def read(self, size: int | None = -1) -> bytes:
        """Read like BytesIO, then report the position once per step."""
        data = super().read(size)
        position = self.tell()
        if position >= self._next:
            self._next = position + self._step
            self._progress(position / self._size)
        return data


def _topic(ulog: Any, name: str, instance: int = 0) -> _Topic | None:
    for data in ulog.data_list:
        if data.name == name and data.multi_id == instance and len(data.data['timestamp']):
            return _Topic(name, data.data)
    return None


def flight_log_of(ulog: Any, size: int = 0, chatter: str = '') -> FlightLog:
    """The flight log of a parsed ``pyulog.ULog`` (read with at least :data:`TOPICS`).

    Args:
        ulog: The parsed log.
        size: The file's size [bytes] (for the messages).
        chatter: What pyulog printed while parsing (its corruption warnings).

    Raises:
        LogImportError: No data, no IMU, or an IMU without the known fields.
    """
    notes: list[str] = []
    if not ulog.data_list and not getattr(ulog, '_filtered_message_ids', None):
        raise LogImportError(f'the ULog holds no data of the topics an import needs ({size} '
                             'bytes: truncated before its data section, or nothing was logged)')
    if ulog.file_corruption or 'corrupt' in chatter.lower():
        notes.append('pyulog found corrupt data in the file and skipped it')
    params = dict(ulog.initial_parameters)
    imu = _imu(ulog, params, notes)
    mag = _optional(notes, 'magnetometer', lambda: _mag(ulog, notes))
    gps = _optional(notes, 'GPS', lambda: _gps(ulog, notes))
    esc = _optional(notes, 'ESC', lambda: _esc(ulog, notes))
    reference = _optional(notes, 'reference', lambda: _reference(ulog, notes))
    mocap = _optional(notes, 'motion capture', lambda: _mocap(ulog, notes))
    delay = params.get('EKF2_GPS_DELAY')
    return FlightLog(
        autopilot='px4', firmware=_firmware(ulog), hardware=_hardware(ulog), imu=imu, mag=mag,
        gps=gps, esc=esc, mocap=mocap, reference=reference,
        gps_delay_s=float(delay) / 1000.0 if delay is not None else None,
        mag_declination_rad=_declination(params), utc_offset_s=_utc_offset(ulog),
        reference_resets=_reference_resets(ulog) if reference is not None else (),
        notes=tuple(notes))


def _optional(notes: list[str], what: str, read: Callable[[], Any]) -> Any:
    try:
        return read()
    except _MissingFieldError as exc:
        notes.append(f'{what} skipped: {exc} (a PX4 version this import does not know)')
        return None


def _firmware(ulog: Any) -> str:
    info = ulog.msg_info_dict
    release = ulog.get_version_info_str()
    version = ulog.get_version_info()
    if release is None and version is not None and any(version[:3]):
        release = f'v{version[0]}.{version[1]}.{version[2]} (dev)'
    git = str(info.get('ver_sw', ''))[:10]
    parts = ['PX4', release or '', f'({git})' if git else '']
    return ' '.join(p for p in parts if p) if release or git else 'PX4 (version not logged)'


def _hardware(ulog: Any) -> str:
    info = ulog.msg_info_dict
    hw = str(info.get('ver_hw', '') or 'unknown')
    sub = str(info.get('ver_hw_subtype', '') or '')
    return f'{hw} {sub}'.strip()


def _declination(params: dict[str, Any]) -> float | None:
    decl_type = params.get('EKF2_DECL_TYPE')
    decl = params.get('EKF2_MAG_DECL')
    if decl is None or decl_type is None or int(decl_type) & 1:
        return None          # bit 0: EKF2 took the World Magnetic Model's value, not the parameter
    return math.radians(float(decl))


def _utc_offset(ulog: Any) -> float | None:
    for name in ('vehicle_gps_position', 'sensor_gps'):
        gps = _topic(ulog, name)
        if gps is None or not gps.has('time_utc_usec'):
            continue
        utc = gps.data['time_utc_usec'].astype(np.float64) * 1e-6
        rel = gps.first('timestamp_time_relative')   # timestamp + rel: when the UTC time held
        if rel is not None:
            t = (gps.data['timestamp'].astype(np.float64) + rel) * 1e-6
        else:
            t = gps.stamps()
        good = utc > 1e9                        # after 2001: set by the receiver
        if good.any():
            return float(np.median(utc[good] - t[good]))
    return None


# --- IMU -------------------------------------------------------------------------------------

def _imu(ulog: Any, params: dict[str, Any], notes: list[str]) -> Imu:
    combined = _topic(ulog, 'sensor_combined')
    gyro, accel = _topic(ulog, 'sensor_gyro'), _topic(ulog, 'sensor_accel')
    if combined is None and (gyro is None or accel is None):
        raise LogImportError('no IMU: the log has neither sensor_combined nor sensor_gyro and '
                             'sensor_accel')
    if gyro is not None and accel is not None:
        raw_rate = min(rate_hz(np.sort(gyro.stamps())), rate_hz(np.sort(accel.stamps())))
        combined_rate = rate_hz(np.sort(combined.stamps())) if combined is not None else 0.0
        board_rot = int(params.get('SENS_BOARD_ROT', 0) or 0)
        if raw_rate > RAW_IMU_FACTOR * combined_rate:
            if board_rot == 0 or combined is None:
                if board_rot:
                    notes.append(f'IMU from sensor_gyro/sensor_accel: SENS_BOARD_ROT={board_rot} '
                                 'is not applied to them, the body axes may be wrong')
                try:
                    return _raw_imu(gyro, accel, combined_rate, notes)
                except _MissingFieldError as exc:
                    if combined is None:
                        raise LogImportError(f'IMU: {exc}') from None
            else:
                notes.append(f'sensor_gyro/sensor_accel ({raw_rate:.0f} Hz) not used: '
                             f'SENS_BOARD_ROT={board_rot} is not applied to them')
    assert combined is not None
    try:
        return _combined_imu(combined, notes)
    except _MissingFieldError as exc:
        raise LogImportError(f'IMU: {exc} (a PX4 version this import does not know)') from None


def _combined_imu(topic: _Topic, notes: list[str]) -> Imu:
    t = topic.data['timestamp'].astype(np.float64) * 1e-6
    gyro = topic.vector('gyro_rad')
    accel = topic.vector('accelerometer_m_s2')
    rel = topic.first('accelerometer_timestamp_relative')
    if rel is not None:
        valid = rel != RELATIVE_TIMESTAMP_INVALID
        if not valid.all():
            notes.append(f'sensor_combined: {int((~valid).sum())} samples without an '
                         'accelerometer sample dropped')
        t, gyro, accel, rel = t[valid], gyro[valid], accel[valid], rel[valid]
        t_accel = t + rel * 1e-6
        if np.any(rel != 0.0) and len(t) > 1 and np.all(np.diff(t_accel) > 0.0):
            accel = interp_columns(t, t_accel, accel)   # the accelerometer at the gyro's times
    _clipping(topic, notes)
    imu = Imu(t_s=t, source='sensor_combined', gyro_frd=gyro, accel_frd=accel)
    return _finite(imu, ('gyro_frd', 'accel_frd')).ordered()


def _clipping(topic: _Topic, notes: list[str]) -> None:
    """Say how many IMU samples PX4 flagged as clipped (``accelerometer_clipping`` bits).

    A clipped sample reads the sensor's range instead of the motion (a hard landing,
    a crash, loose mounting): the estimate around it is not to be trusted.
    """
    for field, what in (('accelerometer_clipping', 'accelerometer'),
                        ('gyro_clipping', 'gyro')):
        bits = topic.first(field)
        if bits is None:
            continue
        bits = bits.astype(np.int64)
        clipped = int(np.count_nonzero(bits))
        if clipped:
            axes = ', '.join(f'{axis} {int(np.count_nonzero(bits & (1 << i)))}'
                             for i, axis in enumerate('xyz'))
            notes.append(f'IMU clipping: PX4 flagged {clipped} {what} samples at the range '
                         f'({axes}); the estimate near them is not to be trusted')


def _raw_imu(gyro: _Topic, accel: _Topic, combined_rate: float, notes: list[str]) -> Imu:
    tg, ta = gyro.stamps(), accel.stamps()
    og, oa = np.argsort(tg, kind='stable'), np.argsort(ta, kind='stable')
    wg, wa = gyro.scalars('x', 'y', 'z')[og], accel.scalars('x', 'y', 'z')[oa]
    tg, ta = tg[og], ta[oa]
    notes.append(f'IMU from sensor_gyro/sensor_accel instance 0 ({rate_hz(tg):.0f} Hz; '
                 f'sensor_combined {combined_rate:.0f} Hz): the drivers\' samples, before the '
                 'thermal and offset calibration')
    imu = Imu(t_s=tg, source='sensor_gyro/sensor_accel[0]', gyro_frd=wg,
              accel_frd=interp_columns(tg, ta, wa))
    return _finite(imu, ('gyro_frd', 'accel_frd'))


def _finite(series: Any, names: tuple[str, ...]) -> Any:
    ok = np.ones(len(series), dtype=bool)
    for name in names:
        value = getattr(series, name)
        ok &= np.all(np.isfinite(value), axis=1) if value.ndim == 2 else np.isfinite(value)
    return series if ok.all() else series.select(ok)


# --- magnetometer, GNSS, ESC -----------------------------------------------------------------

def _selected_mag_instance(ulog: Any) -> int:
    """The vehicle_magnetometer instance EKF2's primary instance used (its device id), else 0.

    A vehicle with an internal and an external compass logs both; the internal one,
    beside the power cables, can be 20 deg off (measured on PX4 v1.14 logs), and
    EKF2 names the one it fuses in ``estimator_selector_status.mag_device_id``.
    """
    selector = _topic(ulog, 'estimator_selector_status')
    if selector is None or not selector.has('mag_device_id'):
        return 0
    wanted = int(selector.data['mag_device_id'][-1])
    for data in ulog.data_list:
        if (data.name == 'vehicle_magnetometer' and 'device_id' in data.data
                and len(data.data['device_id']) and int(data.data['device_id'][-1]) == wanted):
            return int(data.multi_id)
    return 0


def _mag(ulog: Any, notes: list[str]) -> Mag | None:
    instance = _selected_mag_instance(ulog)
    vehicle = _topic(ulog, 'vehicle_magnetometer', instance)
    if vehicle is not None:
        field_g, t = vehicle.vector('magnetometer_ga'), vehicle.stamps()
        source = vehicle.name if instance == 0 else f'{vehicle.name}[{instance}] (EKF2\'s)'
    else:
        sensor = _topic(ulog, 'sensor_mag')
        combined = _topic(ulog, 'sensor_combined')
        if sensor is not None:
            field_g, t, source = sensor.scalars('x', 'y', 'z'), sensor.stamps(), 'sensor_mag[0]'
            notes.append('magnetometer from sensor_mag instance 0 (no vehicle_magnetometer): '
                         'in v1.11 and later these are before the calibration')
        elif combined is not None and combined.has('magnetometer_ga[0]'):
            field_g = combined.vector('magnetometer_ga')
            t = combined.data['timestamp'].astype(np.float64)
            rel = combined.first('magnetometer_timestamp_relative')
            if rel is not None:
                valid = rel != RELATIVE_TIMESTAMP_INVALID
                field_g, t = field_g[valid], (t + rel)[valid]
            t, source = t * 1e-6, 'sensor_combined.magnetometer_ga'
            keep = np.concatenate(([True], np.any(np.diff(field_g, axis=0) != 0.0, axis=1)))
            field_g, t = field_g[keep], t[keep]       # one row per new magnetometer sample
        else:
            return None
    mag = Mag(t_s=t, source=source, field_frd=field_g * TESLA_PER_GAUSS)
    return _finite(mag, ('field_frd',)).ordered()


def _gps(ulog: Any, notes: list[str]) -> Gps | None:
    topic = _topic(ulog, 'vehicle_gps_position')
    source = 'vehicle_gps_position'
    if topic is None:
        topic, source = _topic(ulog, 'sensor_gps'), 'sensor_gps[0]'
    if topic is None:
        return None
    if topic.has('latitude_deg'):
        lat, lon = topic.need('latitude_deg'), topic.need('longitude_deg')
        alt = topic.need('altitude_msl_m')
    else:
        lat, lon = topic.need('lat') * 1e-7, topic.need('lon') * 1e-7
        alt = topic.need('alt') * 1e-3
    n = len(topic)
    valid = topic.first('vel_ned_valid')
    if valid is not None and not valid.any() and np.any(topic.need('fix_type') >= 3):
        notes.append(f'{topic.name}: vel_ned_valid is never set (PX4 SITL before v1.10 left it '
                     'false): the velocity of every 3-D fix is used')
        valid = None
    accuracy = topic.first('s_variance_m_s')
    eph, epv = topic.first('eph'), topic.first('epv')
    nan = np.full(n, np.nan)
    gps = Gps(t_s=topic.stamps(), source=source,
              v_ned=topic.scalars('vel_n_m_s', 'vel_e_m_s', 'vel_d_m_s'),
              speed_accuracy=_positive(accuracy) if accuracy is not None else nan,
              lat_deg=lat, lon_deg=lon, alt_m=alt,
              eph=_positive(eph) if eph is not None else nan,
              epv=_positive(epv) if epv is not None else nan,
              fix_type=topic.need('fix_type').astype(np.int64),
              velocity_valid=(valid != 0) if valid is not None else np.ones(n, dtype=bool))
    return gps.ordered()


def _positive(values: FloatArray) -> FloatArray:
    """Accuracies: non-positive or non-finite ones are unknown (NaN)."""
    return np.where(np.isfinite(values) & (values > 0.0), values, np.nan)


def _esc(ulog: Any, notes: list[str]) -> Esc | None:
    esc = _topic(ulog, 'esc_status')
    if esc is not None and esc.has('esc[0].esc_current'):
        n = len(esc)
        current, rpm = np.zeros((n, 4)), np.zeros((n, 4))
        for i in range(4):
            current[:, i] = esc.first(f'esc[{i}].esc_current') if esc.has(
                f'esc[{i}].esc_current') else 0.0
            if esc.has(f'esc[{i}].esc_rpm'):
                rpm[:, i] = esc.need(f'esc[{i}].esc_rpm')
        if np.any(current != 0.0):
            count = esc.first('esc_count')
            if count is not None and np.max(count) < 4:
                notes.append(f'esc_status reports {int(np.max(count))} ESC(s): the missing '
                             'motors read 0 A')
            volt = esc.first('esc[0].esc_voltage')
            return Esc(t_s=esc.stamps(), source='esc_status', current_a=current, rpm=rpm,
                       voltage_v=volt if volt is not None else np.zeros(n), kind='esc').ordered()
        notes.append('esc_status has no current telemetry (all 0 A): battery current used')
    battery = _topic(ulog, 'battery_status')
    if battery is None:
        return None
    current = battery.need('current_a')
    volt = battery.need('voltage_filtered_v', 'voltage_v')
    ok = np.isfinite(current) & (current >= 0.0)       # -1: not measured
    if not np.any(current[ok] > 0.0):                   # -1 or 0 throughout: no sensor
        notes.append('battery_status has no current measurement: no /uav/esc')
        return None
    series = Esc(t_s=battery.stamps(), source='battery_status[0]',
                 current_a=np.repeat(current[:, None] / 4.0, 4, axis=1),
                 rpm=np.zeros((len(battery), 4)), voltage_v=volt, kind='battery')
    return series.select(ok).ordered()


# --- reference and motion capture --------------------------------------------------------------

def _reference(ulog: Any, notes: list[str]) -> Reference | None:
    att = _topic(ulog, 'vehicle_attitude')
    if att is None:
        return None
    t = att.stamps()
    q, ok = normalized_quaternions(att.vector('q', size=4))
    t, q = t[ok], q[ok]
    order = np.argsort(t, kind='stable')
    t, q = t[order], q[order]
    local = _topic(ulog, 'vehicle_local_position')
    if local is not None:
        tl = local.stamps()
        ol = np.argsort(tl, kind='stable')
        pos = local.scalars('x', 'y', 'z')[ol]
        vel = local.scalars('vx', 'vy', 'vz')[ol]
        good = np.all(np.isfinite(pos), axis=1) & np.all(np.isfinite(vel), axis=1)
        tl, pos, vel = tl[ol][good], pos[good], vel[good]
    if local is None or not len(tl):
        notes.append('no vehicle_local_position: /reference/odom position and velocity are 0')
        pos_at, vel_at = np.zeros((len(t), 3)), np.zeros((len(t), 3))
    else:
        pos_at, vel_at = interp_columns(t, tl, pos), interp_columns(t, tl, vel)
    rate = _topic(ulog, 'vehicle_angular_velocity')
    if rate is not None and rate.has('xyz[0]'):
        tr = rate.stamps()
        orr = np.argsort(tr, kind='stable')
        omega = hold_columns(t, tr[orr], rate.vector('xyz')[orr])
    elif att.has('rollspeed', 'pitchspeed', 'yawspeed'):
        omega = att.scalars('rollspeed', 'pitchspeed', 'yawspeed')[ok][order]
    else:
        omega = np.zeros((len(t), 3))
    return Reference(t_s=t, source='vehicle_attitude+vehicle_local_position', q_ned_frd=q,
                     position_ned=pos_at, v_ned=vel_at, omega_frd=np.nan_to_num(omega))


def _reference_resets(ulog: Any) -> tuple[tuple[float, float], ...]:
    """(boot time [s], size [deg]) of each jump of vehicle_attitude (``quat_reset_counter``)."""
    att = _topic(ulog, 'vehicle_attitude')
    if att is None or not att.has('quat_reset_counter', 'delta_q_reset[0]'):
        return ()
    t = att.stamps()
    counter = att.data['quat_reset_counter'].astype(np.int64)
    dq = att.vector('delta_q_reset', size=4)
    changed = np.nonzero(np.diff(counter) != 0)[0] + 1
    out = []
    for i in changed:
        w = min(1.0, abs(float(dq[i, 0])))
        out.append((float(t[i]), math.degrees(2.0 * math.acos(w))))
    return tuple(out)


#: Frame codes of vehicle_odometry meaning NED: (field, value).
_NED_FRAME = {'local_frame': 0, 'pose_frame': 1}
_FRD_FRAME = {'local_frame': 1, 'pose_frame': 2}


def _mocap(ulog: Any, notes: list[str]) -> Pose | None:
    for name in ('vehicle_mocap_odometry', 'vehicle_visual_odometry'):
        topic = _topic(ulog, name)
        if topic is None:
            continue
        if topic.has('position[0]'):
            pos, frame_field = topic.vector('position'), 'pose_frame'
        else:
            pos, frame_field = topic.scalars('x', 'y', 'z'), 'local_frame'
        q, ok = normalized_quaternions(topic.vector('q', size=4))
        frame = topic.first(frame_field)
        ok &= np.all(np.isfinite(pos), axis=1)
        if frame is not None:
            ned = frame == _NED_FRAME[frame_field]
            frd = frame == _FRD_FRAME[frame_field]
            if frd.any():
                notes.append(f'{name}: {int(frd.sum())} poses in an FRD world frame (arbitrary '
                             'heading) skipped: only NED poses are imported')
            ok &= ned
        if not ok.any():
            notes.append(f'{name}: no pose with a valid NED position and attitude')
            continue
        pose = Pose(t_s=topic.stamps(), source=name, position_ned=pos, q_ned_frd=q)
        return pose.select(ok).ordered()
    return None
