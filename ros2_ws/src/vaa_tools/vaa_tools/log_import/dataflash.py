"""ArduPilot DataFlash (``.bin``) -> :class:`~.flight_log.FlightLog`, with pymavlink's DFReader.

DFReader indexes the file (the offset of every message, by type) and parses
its FMT definitions; the columns this import needs are then decoded all at
once with numpy from those offsets and formats, with DFReader's scaling of
the format characters (``c``/``C``/``e``/``E`` x 0.01, ``L`` x 1e-7): a
60 s log takes milliseconds instead of the seconds one DFMessage per sample
would.

Messages (ArduPilot body FRD, world NED; the first instance where a message
has several: ``I``/``C``/``Inst`` = 0):

* IMU ``GyrX..Z`` [rad/s], ``AccX..Z`` [m/s^2, specific force], ``TimeUS``.
* MAG ``MagX..Z`` [mGauss, offsets applied as logged] -> tesla.
* GPS ``Status`` (>= 3: 3-D fix), ``Lat``, ``Lng`` [deg], ``Alt`` [m AMSL],
  ``Spd`` [m/s] and ``GCrs`` [deg] -> north/east velocity, ``VZ`` [m/s,
  down]; GPA (same ``TimeUS`` as its GPS sample) ``SAcc`` [m/s], ``HAcc``,
  ``VAcc`` [m]; ``GWk``/``GMS`` give the UTC offset.
* Reference: ATT ``Roll, Pitch, Yaw`` [deg, ZYX Euler] (else XKQ/NKQ ``Q1..Q4``),
  with XKF1 (EKF3 core 0; else NKF1, EKF2; else EKF1, the EKF of ArduPilot
  3.2-3.3) ``PN, PE, PD``, ``VN, VE, VD``
  and the RATE message's ``R, P, Y`` [deg/s] at the attitude's stamps.
* ESC ``Curr`` [A] of instances 0-3 (``RPM``, ``Volt``), else BAT (instance 0;
  else CURR) ``Curr`` / 4 per motor; none when the current never exceeds 0.
* Logs before ArduPilot 3.3 stamp in ``TimeMS`` [ms] (the GPS message in
  ``T``, its ``TimeMS`` being the GPS time of week).
* PARM: GPS delay (``EK3_GPS_DELAY``, ``GPS1_DELAY_MS``, ``GPS_DELAY_MS``,
  ``EK2_GPS_DELAY``: the first one above 0) [ms]; ``COMPASS_DEC`` [rad]
  when set (non-zero) or when ``COMPASS_AUTODEC`` is 0; the last logged value.
"""

from __future__ import annotations

import contextlib
import io
import re
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np

from vaa_tools.log_import.flight_log import (
    TESLA_PER_MILLIGAUSS,
    Esc,
    FlightLog,
    FloatArray,
    Gps,
    Imu,
    LogImportError,
    Mag,
    Reference,
    hold_columns,
    interp_columns,
    normalized_quaternions,
)

#: A DataFlash log starts with a FMT message: head bytes A3 95, then type 0x80.
MAGIC = b'\xa3\x95\x80'
#: Size of a FMT message [bytes].
FMT_LENGTH = 89
#: Unix time of the GPS epoch (1980-01-06) [s] and GPS - UTC since 2017 [s].
GPS_EPOCH_UNIX_S = 315964800
GPS_LEAP_S = 18
#: Message types that are definitions, not data.
_DEFINITIONS = {'FMT', 'FMTU', 'UNIT', 'MULT', 'PARM', 'MSG', 'VER', 'FILE'}
#: struct codes of DFReader's formats -> numpy types.
_NUMPY = {'b': 'i1', 'B': 'u1', 'h': '<i2', 'H': '<u2', 'i': '<i4', 'I': '<u4', 'q': '<i8',
          'Q': '<u8', 'f': '<f4', 'd': '<f8', 'e': '<f2'}
_BOARD = re.compile(r'^(\S+) [0-9A-F]{8} [0-9A-F]{8} [0-9A-F]{8}$')


def read_dataflash(path: str | Path,
                   progress: Callable[[float], None] | None = None) -> FlightLog:
    """Read an ArduPilot DataFlash binary log.

    Args:
        path: The ``.bin`` file.
        progress: Called with the fraction indexed (0-1).

    Returns:
        The flight log (not yet windowed or rate-checked).

    Raises:
        LogImportError: Not a DataFlash log, truncated before any data, or no IMU.
    """
    from pymavlink import DFReader

    path = Path(path)
    try:
        with open(path, 'rb') as f:
            head = f.read(FMT_LENGTH)
    except OSError as exc:
        raise LogImportError(f'cannot read {path}: {exc.strerror}') from None
    if head[:len(MAGIC)] != MAGIC:
        raise LogImportError(f'{path.name}: not an ArduPilot DataFlash log (it does not start '
                             'with a FMT message, bytes A3 95 80)')
    if len(head) < FMT_LENGTH:
        raise LogImportError(f'{path.name}: truncated DataFlash log ({len(head)} bytes, less '
                             'than one FMT message)')
    chatter = io.StringIO()
    callback = (lambda pct: progress(pct / 100.0)) if progress is not None else None
    try:
        with contextlib.redirect_stdout(chatter), contextlib.redirect_stderr(chatter):
            reader = DFReader.DFReader_binary(str(path), progress_callback=callback)
    except Exception as exc:  # noqa: BLE001  DFReader raises bare Exception on bad formats
        raise LogImportError(f'{path.name}: corrupt DataFlash log ({type(exc).__name__}: '
                             f'{" ".join(str(exc).split())})') from None
    try:
        return flight_log_of(_Log(reader), chatter.getvalue())
    finally:
        reader.close()


class _Log:
    """Columns of DataFlash messages, decoded with numpy from DFReader's index."""

    def __init__(self, reader: Any):
        self.reader = reader
        self.bytes = np.frombuffer(reader.data_map[:], dtype=np.uint8)   # a copy: the map closes
        self.ids: dict[str, int] = {}
        for type_id, fmt in reader.formats.items():
            if fmt.name not in self.ids or len(reader.offsets[type_id]):
                self.ids[fmt.name] = type_id
        self._cache: dict[str, dict[str, np.ndarray] | None] = {}

    def format_of(self, name: str, column: str) -> str:
        """The format character of a column (``''`` when not logged)."""
        type_id = self.ids.get(name)
        if type_id is None:
            return ''
        fmt = self.reader.formats[type_id]
        return fmt.format[fmt.colhash[column]] if column in fmt.colhash else ''

    def counts(self) -> dict[str, int]:
        """Messages per type name."""
        return {name: len(self.reader.offsets[i]) for name, i in self.ids.items()}

    def table(self, name: str) -> dict[str, np.ndarray] | None:
        """Every column of message ``name`` (scaled as DFReader scales it), None if not logged."""
        if name in self._cache:
            return self._cache[name]
        type_id = self.ids.get(name)
        result = None
        if type_id is not None and len(self.reader.offsets[type_id]):
            result = self._decode(self.reader.formats[type_id],
                                  np.asarray(self.reader.offsets[type_id], dtype=np.int64))
        self._cache[name] = result
        return result

    def _decode(self, fmt: Any, offsets: np.ndarray) -> dict[str, np.ndarray] | None:
        body = fmt.len - 3
        offsets = offsets[offsets + fmt.len <= self.bytes.shape[0]]   # a cut last message
        if not len(offsets) or body <= 0:
            return None
        dtype = _dtype(fmt)
        if dtype.itemsize != body:
            return None                          # a format whose length does not match it
        index = offsets[:, None] + (3 + np.arange(body))
        records = self.bytes[index].reshape(-1).view(dtype)
        columns: dict[str, np.ndarray] = {}
        for i, column in enumerate(fmt.columns):
            values = records[f'f{i}']
            mult = fmt.msg_mults[i]
            if values.dtype.kind in 'iuf':
                values = values.astype(np.float64)
                if mult is not None:
                    values = values / (1.0 / mult) if 0.0 < mult < 1.0 else values * mult
            columns[column] = values
        return columns


def _dtype(fmt: Any) -> np.dtype:
    fields = []
    for i, code in enumerate(re.findall(r'\d*[a-zA-Z?]', fmt.msg_struct.lstrip('<'))):
        if code.endswith('s'):
            fields.append((f'f{i}', f'S{code[:-1]}'))
        elif code[-1] in _NUMPY and len(code) == 1:
            fields.append((f'f{i}', _NUMPY[code]))
        else:
            raise LogImportError(f'{fmt.name}: unsupported DataFlash field code {code!r}')
    return np.dtype(fields)


def _instance(table: dict[str, np.ndarray], *names: str, value: int = 0) -> np.ndarray:
    """Mask of the rows of instance ``value`` (every row when the message has no instance)."""
    for name in names:
        if name in table:
            return table[name] == value
    return np.ones(len(next(iter(table.values()))), dtype=bool)


def _time_s(table: dict[str, np.ndarray]) -> FloatArray:
    """Boot time [s] of a message's rows.

    ``TimeUS``, else (ArduPilot before 3.3) ``T`` of the GPS message (its
    ``TimeMS`` is the GPS time of week) or ``TimeMS`` of the others.
    """
    if 'TimeUS' in table:
        return table['TimeUS'] * 1e-6
    if 'T' in table and 'Week' in table:
        return table['T'] * 1e-3
    if 'TimeMS' in table:
        return table['TimeMS'] * 1e-3
    raise LogImportError('a message without TimeUS/TimeMS (DataFlash logs before ArduPilot 3.3 '
                         'are not supported)')


def _columns(table: dict[str, np.ndarray], names: tuple[str, ...], message: str) -> FloatArray:
    missing = [n for n in names if n not in table]
    if missing:
        raise LogImportError(f'{message} has no {", ".join(missing)} (an ArduPilot version this '
                             'import does not know)')
    return np.column_stack([table[n] for n in names])


def _strings(values: np.ndarray) -> list[str]:
    return [v.split(b'\0', 1)[0].decode('utf-8', 'replace') for v in values.tolist()]


def flight_log_of(log: _Log, chatter: str = '') -> FlightLog:
    """The flight log of an indexed DataFlash file.

    Raises:
        LogImportError: Nothing but definitions (truncated), no IMU, or an
            IMU message without the known columns.
    """
    notes: list[str] = []
    counts = log.counts()
    if not any(n for name, n in counts.items() if name not in _DEFINITIONS):
        raise LogImportError(f'truncated DataFlash log: {log.bytes.shape[0]} bytes with format '
                             'definitions but no data message')
    if 'Skipped' in chatter or 'bad' in chatter.lower():
        notes.append('DFReader skipped corrupt bytes in the file')
    params = _params(log)
    imu = _imu(log)
    mag = _mag(log)
    gps = _gps(log, notes)
    return FlightLog(
        autopilot='ardupilot', firmware=_firmware(log), hardware=_hardware(log), imu=imu,
        mag=mag, gps=gps, esc=_esc(log, notes), reference=_reference(log, notes),
        gps_delay_s=_gps_delay(params, notes), mag_declination_rad=_declination(params),
        utc_offset_s=_utc_offset(log), notes=tuple(notes))


def _params(log: _Log) -> dict[str, float]:
    table = log.table('PARM')
    if table is None or 'Name' not in table:
        return {}
    return dict(zip(_strings(table['Name']), table['Value'].tolist(), strict=True))


def _gps_delay(params: dict[str, float], notes: list[str]) -> float | None:
    for name in ('EK3_GPS_DELAY', 'GPS1_DELAY_MS', 'GPS_DELAY_MS', 'EK2_GPS_DELAY'):
        value = params.get(name)
        if value is not None and value > 0.0:
            return value / 1000.0
    if any(n in params for n in ('GPS1_DELAY_MS', 'GPS_DELAY_MS')):
        notes.append('GPS delay parameter 0 (the receiver driver\'s default lag): not recorded')
    return None


def _declination(params: dict[str, float]) -> float | None:
    decl = params.get('COMPASS_DEC')
    if decl is None:
        return None
    if decl != 0.0 or params.get('COMPASS_AUTODEC', 1.0) == 0.0:
        return float(decl)
    return None


def _messages(log: _Log) -> list[str]:
    table = log.table('MSG')
    return _strings(table['Message']) if table is not None and 'Message' in table else []


def _firmware(log: _Log) -> str:
    ver = log.table('VER')
    if ver is not None and 'FWS' in ver:
        text = _strings(ver['FWS'])[0]
        if text:
            return text
    for text in _messages(log):
        if text.startswith(('Ardu', 'APM:')) or re.match(r'^\w+ V\d+\.\d+', text):
            return text
    return 'ArduPilot (version not logged)'


def _hardware(log: _Log) -> str:
    for text in _messages(log):
        match = _BOARD.match(text)
        if match:
            return match.group(1)
    ver = log.table('VER')
    if ver is not None and 'APJ' in ver:
        return f'board id {int(ver["APJ"][0])}'
    return 'unknown'


def _utc_offset(log: _Log) -> float | None:
    """UTC minus boot time [s] from the GPS week and time of week (leap seconds: 18 s)."""
    gps = log.table('GPS')
    if gps is None:
        return None
    if 'GWk' in gps and 'GMS' in gps:
        week, tow_ms = gps['GWk'], gps['GMS']
    elif 'Week' in gps and 'TimeMS' in gps:
        week, tow_ms = gps['Week'], gps['TimeMS']
    else:
        return None
    good = (week > 0) & _instance(gps, 'I')
    if not good.any():
        return None
    unix = GPS_EPOCH_UNIX_S + week[good] * 604800.0 + tow_ms[good] * 1e-3 - GPS_LEAP_S
    return float(np.median(unix - _time_s(gps)[good]))


# --- streams -----------------------------------------------------------------------------------

def _imu(log: _Log) -> Imu:
    table = log.table('IMU')
    if table is None:
        raise LogImportError('no IMU: the log has no IMU message (LOG_BITMASK without IMU?)')
    rows = _instance(table, 'I')
    gyro = _columns(table, ('GyrX', 'GyrY', 'GyrZ'), 'IMU')[rows]
    accel = _columns(table, ('AccX', 'AccY', 'AccZ'), 'IMU')[rows]
    imu = Imu(t_s=_time_s(table)[rows], source='IMU[0]', gyro_frd=gyro, accel_frd=accel)
    ok = np.all(np.isfinite(gyro), axis=1) & np.all(np.isfinite(accel), axis=1)
    return imu.select(ok).ordered()


def _mag(log: _Log) -> Mag | None:
    table = log.table('MAG')
    if table is None:
        return None
    rows = _instance(table, 'I')
    field = _columns(table, ('MagX', 'MagY', 'MagZ'), 'MAG')[rows] * TESLA_PER_MILLIGAUSS
    return Mag(t_s=_time_s(table)[rows], source='MAG[0]', field_frd=field).ordered()


def _gps(log: _Log, notes: list[str]) -> Gps | None:
    table = log.table('GPS')
    if table is None:
        return None
    rows = _instance(table, 'I')
    t = _time_s(table)[rows]
    speed, course = table['Spd'][rows], np.radians(table['GCrs'][rows])
    v_ned = np.column_stack([speed * np.cos(course), speed * np.sin(course), table['VZ'][rows]])
    n = len(t)
    accuracy, eph, epv = np.full(n, np.nan), np.full(n, np.nan), np.full(n, np.nan)
    gpa = log.table('GPA')
    if gpa is not None and 'SAcc' in gpa:
        g_rows = _instance(gpa, 'I')
        tg = _time_s(gpa)[g_rows]
        order = np.argsort(tg, kind='stable')
        tg = tg[order]
        k = np.clip(np.searchsorted(tg, t), 0, len(tg) - 1)
        same = np.abs(tg[k] - t) < 5e-4 if len(tg) else np.zeros(n, dtype=bool)
        for out, name in ((accuracy, 'SAcc'), (eph, 'HAcc'), (epv, 'VAcc')):
            if name in gpa:
                values = gpa[name][g_rows][order][k]
                out[same] = np.where(values[same] > 0.0, values[same], np.nan)
        if not same.any():
            notes.append('GPA messages do not share the GPS stamps: speed accuracy unknown')
    else:
        notes.append('no GPA message: GPS speed and position accuracies unknown')
    gps = Gps(t_s=t, source='GPS[0]', v_ned=v_ned, speed_accuracy=accuracy,
              lat_deg=table['Lat'][rows], lon_deg=table['Lng'][rows], alt_m=table['Alt'][rows],
              eph=eph, epv=epv, fix_type=table['Status'][rows].astype(np.int64),
              velocity_valid=np.ones(n, dtype=bool))
    return gps.ordered()


def _esc(log: _Log, notes: list[str]) -> Esc | None:
    table = log.table('ESC')
    if table is not None and 'Curr' in table:
        inst = next((table[n] for n in ('Instance', 'I') if n in table), None)
        t_all = _time_s(table)
        if inst is not None and np.any(inst == 0):
            t0 = t_all[inst == 0]
            current, rpm = np.zeros((len(t0), 4)), np.zeros((len(t0), 4))
            volt = table['Volt'][inst == 0] if 'Volt' in table else np.zeros(len(t0))
            present = []
            for i in range(4):
                mine = inst == i
                if mine.any():
                    present.append(i)
                    current[:, i] = hold_columns(t0, t_all[mine], table['Curr'][mine])
                    if 'RPM' in table:
                        rpm[:, i] = hold_columns(t0, t_all[mine], table['RPM'][mine])
            if len(present) < 4:
                notes.append(f'ESC telemetry of motor(s) {present} only: the others read 0 A')
            return Esc(t_s=t0, source='ESC', current_a=current, rpm=rpm, voltage_v=volt,
                       kind='esc').ordered()
    for name in ('BAT', 'CURR'):
        bat = log.table(name)
        if bat is None or 'Curr' not in bat:
            continue
        rows = _instance(bat, 'Inst', 'I')
        current, volt = bat['Curr'][rows], bat['Volt'][rows]
        if log.format_of(name, 'Curr') == 'h':       # ArduPilot before 3.3: 10 mA, 10 mV
            current, volt = current / 100.0, volt / 100.0
        if not np.any(current > 0.0):
            notes.append(f'{name}.Curr is never above 0 A (no current sensor): no /uav/esc')
            return None
        return Esc(t_s=_time_s(bat)[rows], source=name, current_a=np.repeat(
                       current[:, None] / 4.0, 4, axis=1), rpm=np.zeros((len(current), 4)),
                   voltage_v=volt, kind='battery').ordered()
    return None


def quaternion_of_euler(roll: FloatArray, pitch: FloatArray, yaw: FloatArray) -> FloatArray:
    """ZYX Euler angles [rad] (ArduPilot's) -> ``q_ned_frd`` rows (w, x, y, z).

    The rotation is ``Rz(yaw) Ry(pitch) Rx(roll)`` (body FRD into NED).
    """
    cr, sr = np.cos(roll / 2), np.sin(roll / 2)
    cp, sp = np.cos(pitch / 2), np.sin(pitch / 2)
    cy, sy = np.cos(yaw / 2), np.sin(yaw / 2)
    return np.column_stack([cr * cp * cy + sr * sp * sy, sr * cp * cy - cr * sp * sy,
                            cr * sp * cy + sr * cp * sy, cr * cp * sy - sr * sp * cy])


def _attitude(log: _Log) -> tuple[FloatArray, FloatArray, str] | None:
    att = log.table('ATT')
    if att is not None and all(k in att for k in ('Roll', 'Pitch', 'Yaw')):
        q = quaternion_of_euler(np.radians(att['Roll']), np.radians(att['Pitch']),
                                np.radians(att['Yaw']))
        return _time_s(att), q, 'ATT'
    for name in ('XKQ', 'NKQ', 'XKQ1', 'NKQ1'):
        table = log.table(name)
        if table is not None and 'Q1' in table:
            rows = _instance(table, 'C')
            q = _columns(table, ('Q1', 'Q2', 'Q3', 'Q4'), name)[rows]
            return _time_s(table)[rows], q, name
    return None


def _reference(log: _Log, notes: list[str]) -> Reference | None:
    attitude = _attitude(log)
    if attitude is None:
        return None
    t, q, source = attitude
    q, ok = normalized_quaternions(q)
    order = np.argsort(t[ok], kind='stable')
    t, q = t[ok][order], q[ok][order]
    pos_at, vel_at = np.zeros((len(t), 3)), np.zeros((len(t), 3))
    for name in ('XKF1', 'NKF1', 'EKF1'):
        ekf = log.table(name)
        if ekf is None or 'PN' not in ekf:
            continue
        rows = _instance(ekf, 'C')
        te = _time_s(ekf)[rows]
        oe = np.argsort(te, kind='stable')
        pos = _columns(ekf, ('PN', 'PE', 'PD'), name)[rows][oe]
        vel = _columns(ekf, ('VN', 'VE', 'VD'), name)[rows][oe]
        pos_at, vel_at = interp_columns(t, te[oe], pos), interp_columns(t, te[oe], vel)
        source += f'+{name}'
        break
    else:
        notes.append('no XKF1/NKF1/EKF1: /reference/odom position and velocity are 0')
    omega = np.zeros((len(t), 3))
    rate = log.table('RATE')
    if rate is not None and all(k in rate for k in ('R', 'P', 'Y')):
        tr = _time_s(rate)
        orr = np.argsort(tr, kind='stable')
        omega = hold_columns(t, tr[orr], np.radians(_columns(rate, ('R', 'P', 'Y'), 'RATE'))[orr])
    return Reference(t_s=t, source=source, q_ned_frd=q, position_ned=pos_at, v_ned=vel_at,
                     omega_frd=omega)

