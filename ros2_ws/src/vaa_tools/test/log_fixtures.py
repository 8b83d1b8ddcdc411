"""Simulated flights with known values, written as PX4 ULog and ArduPilot DataFlash logs.

The flight: level (roll = pitch = 0), yawing at a constant rate, flying at a
constant NED velocity, so the specific force is exactly -g on body FRD z and
every sensor value is known in closed form (:class:`Truth`).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from dataflash_writer import DataFlashWriter
from ulog_writer import ULogWriter

G = 9.80665
EARTH_RADIUS_M = 6_371_000.0


@dataclass(frozen=True)
class Truth:
    """The simulated flight; times are boot time [s]."""

    t_start: float = 20.0                    # first sample [s boot]
    yaw0: float = 0.3                        # [rad]
    yaw_rate: float = 0.2                    # [rad/s] about body down
    v_ned: tuple[float, float, float] = (3.0, -1.5, 0.4)      # [m/s]
    p0_ned: tuple[float, float, float] = (5.0, -2.0, -10.0)   # [m]
    mag_ned_gauss: tuple[float, float, float] = (0.21, 0.02, 0.43)
    lat0: float = 47.397742
    lon0: float = 8.545594
    alt0: float = 488.0
    utc_at_boot_s: float = 1_767_225_600.0    # 2026-01-01 00:00:00 UTC

    def times(self, rate_hz: float, duration: float) -> np.ndarray:
        """Sample times [s boot] at ``rate_hz`` over ``duration`` s from ``t_start``."""
        return self.t_start + np.arange(int(round(duration * rate_hz))) / rate_hz

    def yaw(self, t: np.ndarray) -> np.ndarray:
        """Heading [rad]."""
        return self.yaw0 + self.yaw_rate * (t - self.t_start)

    def q_ned_frd(self, t: np.ndarray) -> np.ndarray:
        """Attitude rows (w, x, y, z): a rotation about down by the yaw."""
        psi = self.yaw(t)
        zero = np.zeros_like(psi)
        return np.column_stack([np.cos(psi / 2), zero, zero, np.sin(psi / 2)])

    def position_ned(self, t: np.ndarray) -> np.ndarray:
        """Position [m, NED]."""
        return np.asarray(self.p0_ned) + np.outer(t - self.t_start, self.v_ned)

    def mag_frd_gauss(self, t: np.ndarray) -> np.ndarray:
        """The earth field in body axes [G]: R(yaw)^T m_ned."""
        psi = self.yaw(t)
        mn, me, md = self.mag_ned_gauss
        return np.column_stack([mn * np.cos(psi) + me * np.sin(psi),
                                -mn * np.sin(psi) + me * np.cos(psi), np.full_like(psi, md)])

    def lat_lon(self, t: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Latitude and longitude [deg] of the position."""
        p = self.position_ned(t)
        lat = self.lat0 + np.degrees(p[:, 0] / EARTH_RADIUS_M)
        lon = self.lon0 + np.degrees(p[:, 1] / (EARTH_RADIUS_M * math.cos(math.radians(
            self.lat0))))
        return lat, lon


TRUTH = Truth()


def us(t: np.ndarray) -> list[int]:
    """Seconds -> integer microseconds."""
    return [int(round(v * 1e6)) for v in t]


# --- PX4 -------------------------------------------------------------------------------------

SENSOR_COMBINED = ['uint64_t timestamp', 'float[3] gyro_rad', 'uint32_t gyro_integral_dt',
                   'int32_t accelerometer_timestamp_relative', 'float[3] accelerometer_m_s2',
                   'uint32_t accelerometer_integral_dt', 'uint8_t accelerometer_clipping',
                   'uint8_t[3] _padding0']
ESC_REPORT = ['uint64_t timestamp', 'uint32_t esc_errorcount', 'int32_t esc_rpm',
              'float esc_voltage', 'float esc_current', 'float esc_temperature',
              'uint8_t esc_address', 'uint8_t[3] _padding0']


def px4_ulog(path: Path, *, variant: str = 'v1.13', duration: float = 4.0,
             imu_hz: float = 250.0, mag_hz: float = 50.0, gps_hz: float | None = 5.0,
             imu: bool = True, raw_imu_hz: float | None = None, mocap: bool = False,
             esc: str | None = 'battery', decl_type: int = 0, filler_hz: float = 0.0,
             gps_velocity_valid: int = 1, second_mag: bool = False,
             attitude_reset: tuple[float, float] | None = None, clipped: int = 0,
             truth: Truth = TRUTH) -> Path:
    """Write a ULog of the simulated flight; ``variant`` picks the PX4 field names.

    ``'v1.13'``: vehicle_gps_position with lat/lon [1e-7 deg] and alt [mm],
    vehicle_magnetometer, the old vehicle_odometry (local_frame, x, y, z);
    ``'v1.14'``: sensor_gps with latitude_deg etc. and timestamp_sample,
    sensor_mag, the new vehicle_odometry (pose_frame, position).
    ``second_mag`` (v1.13) logs a second vehicle_magnetometer (device 10, its
    field turned 90 deg) that estimator_selector_status names as EKF2's, the
    first one then reading the field turned 30 deg (a disturbed internal compass).
    ``attitude_reset`` = (t [s after the start], angle [deg]) bumps
    vehicle_attitude's quat_reset_counter there with a yaw delta_q_reset.
    ``filler_hz`` > 0 adds the bulk of a real log: 12 topics the import does
    not read (48 floats each) at that rate.
    """
    w = ULogWriter(start_us=int(truth.t_start * 1e6))
    w.add_info('char[40]', 'ver_sw', '0123456789abcdef0123456789abcdef01234567')
    w.add_info('uint32_t', 'ver_sw_release', 0x010E00FF if variant == 'v1.14' else 0x010D03FF)
    w.add_info('char[10]', 'ver_hw', 'PX4_FMU_V5')
    w.add_parameter('EKF2_GPS_DELAY', 110.0)
    w.add_parameter('EKF2_DECL_TYPE', decl_type)
    w.add_parameter('EKF2_MAG_DECL', 2.5)
    w.add_parameter('SENS_BOARD_ROT', 0)
    w.add_format('sensor_combined', SENSOR_COMBINED)
    w.add_format('vehicle_attitude', ['uint64_t timestamp', 'uint64_t timestamp_sample',
                                      'float[4] q', 'float[4] delta_q_reset',
                                      'uint8_t quat_reset_counter', 'uint8_t[7] _padding0'])
    w.add_format('vehicle_local_position', [
        'uint64_t timestamp', 'uint64_t timestamp_sample', 'bool xy_valid', 'bool z_valid',
        'bool v_xy_valid', 'bool v_z_valid', 'float x', 'float y', 'float z', 'float vx',
        'float vy', 'float vz'])
    w.add_format('vehicle_angular_velocity', ['uint64_t timestamp', 'uint64_t timestamp_sample',
                                              'float[3] xyz'])
    for name in ('sensor_gyro', 'sensor_accel'):
        w.add_format(name, ['uint64_t timestamp', 'uint64_t timestamp_sample',
                            'uint32_t device_id', 'float x', 'float y', 'float z',
                            'float temperature'])
    if variant == 'v1.14':
        w.add_format('sensor_mag', ['uint64_t timestamp', 'uint64_t timestamp_sample',
                                    'uint32_t device_id', 'float x', 'float y', 'float z',
                                    'float temperature'])
        w.add_format('sensor_gps', [
            'uint64_t timestamp', 'uint64_t timestamp_sample', 'double latitude_deg',
            'double longitude_deg', 'double altitude_msl_m', 'uint64_t time_utc_usec',
            'float s_variance_m_s', 'float eph', 'float epv', 'float vel_n_m_s',
            'float vel_e_m_s', 'float vel_d_m_s', 'uint8_t fix_type', 'bool vel_ned_valid'])
        w.add_format('vehicle_mocap_odometry', [
            'uint64_t timestamp', 'uint64_t timestamp_sample', 'float[3] position', 'float[4] q',
            'float[3] velocity', 'uint8_t pose_frame', 'uint8_t velocity_frame'])
    else:
        w.add_format('vehicle_magnetometer', ['uint64_t timestamp', 'uint64_t timestamp_sample',
                                              'uint32_t device_id', 'float[3] magnetometer_ga'])
        w.add_format('vehicle_gps_position', [
            'uint64_t timestamp', 'uint64_t time_utc_usec', 'int32_t lat', 'int32_t lon',
            'int32_t alt', 'float s_variance_m_s', 'float eph', 'float epv',
            'float vel_n_m_s', 'float vel_e_m_s', 'float vel_d_m_s', 'uint8_t fix_type',
            'bool vel_ned_valid'])
        w.add_format('vehicle_mocap_odometry', [
            'uint64_t timestamp', 'uint64_t timestamp_sample', 'float x', 'float y', 'float z',
            'float[4] q', 'uint8_t local_frame'])
    w.add_format('esc_report', ESC_REPORT)
    w.add_format('esc_status', ['uint64_t timestamp', 'uint16_t counter', 'uint8_t esc_count',
                                'uint8_t esc_connectiontype', 'esc_report[8] esc'])
    w.add_format('battery_status', ['uint64_t timestamp', 'float voltage_v',
                                    'float voltage_filtered_v', 'float current_a'])
    g = truth.yaw_rate
    if imu:
        t = truth.times(imu_hz, duration)
        sid = w.subscribe('sensor_combined')
        rel = 500 if variant == 'v1.14' else 0
        w.add_many(sid, [(ts, 0.0, 0.0, g, 4000, rel, 0.0, 0.0, -G, 4000,
                          4 if k < clipped else 0, 0, 0, 0)       # bit 2: z clipped
                         for k, ts in enumerate(us(t))])
    if raw_imu_hz:
        t = truth.times(raw_imu_hz, duration)
        gid, aid = w.subscribe('sensor_gyro'), w.subscribe('sensor_accel')
        w.add_many(gid, [(ts + 100, ts, 7, 0.0, 0.0, g, 40.0) for ts in us(t)])
        w.add_many(aid, [(ts + 100, ts, 8, 0.0, 0.0, -G, 40.0) for ts in us(t)])
    tm = truth.times(mag_hz, duration)
    mag = truth.mag_frd_gauss(tm)
    if variant == 'v1.14':
        mid = w.subscribe('sensor_mag')
        w.add_many(mid, [(ts + 3000, ts, 9, *m, 35.0) for ts, m in zip(us(tm), mag.tolist(),
                                                                         strict=True)])
    elif second_mag:
        def turned(deg):
            c, s_ = np.cos(np.radians(deg)), np.sin(np.radians(deg))
            return np.column_stack([c * mag[:, 0] - s_ * mag[:, 1],
                                    s_ * mag[:, 0] + c * mag[:, 1], mag[:, 2]])
        mid = w.subscribe('vehicle_magnetometer', 0)
        w.add_many(mid, [(ts + 3000, ts, 9, *m) for ts, m in zip(us(tm), turned(30.0).tolist(),
                                                                 strict=True)])
        mid1 = w.subscribe('vehicle_magnetometer', 1)
        w.add_many(mid1, [(ts + 3000, ts, 10, *m) for ts, m in zip(us(tm), mag.tolist(),
                                                                   strict=True)])
        w.add_format('estimator_selector_status', ['uint64_t timestamp', 'uint32_t mag_device_id',
                                                   'uint8_t primary_instance'])
        sel = w.subscribe('estimator_selector_status')
        w.add_many(sel, [(ts, 10, 0) for ts in us(truth.times(1.0, duration))])
    else:
        mid = w.subscribe('vehicle_magnetometer')
        w.add_many(mid, [(ts + 3000, ts, 9, *m) for ts, m in zip(us(tm), mag.tolist(),
                                                                 strict=True)])
    if gps_hz:
        tg = truth.times(gps_hz, duration)
        lat, lon = truth.lat_lon(tg)
        alt = truth.alt0 - truth.position_ned(tg)[:, 2]
        utc = [int(round((truth.utc_at_boot_s + v) * 1e6)) for v in tg]
        vn, ve, vd = truth.v_ned
        if variant == 'v1.14':
            sid = w.subscribe('sensor_gps')
            w.add_many(sid, [(ts + 100_000, ts, la, lo, al, u, 0.3, 1.2, 1.8, vn, ve, vd, 3, 1)
                             for ts, la, lo, al, u in zip(us(tg), lat, lon, alt, utc,
                                                          strict=True)])
        else:
            sid = w.subscribe('vehicle_gps_position')
            w.add_many(sid, [(ts, u, int(round(la * 1e7)), int(round(lo * 1e7)),
                              int(round(al * 1e3)), 0.3, 1.2, 1.8, vn, ve, vd, 3,
                              gps_velocity_valid)
                             for ts, la, lo, al, u in zip(us(tg), lat, lon, alt, utc,
                                                          strict=True)])
    ta = truth.times(100.0, duration)
    aid = w.subscribe('vehicle_attitude')
    reset_rows = []
    for ts, q in zip(us(ta), truth.q_ned_frd(ta).tolist(), strict=True):
        if attitude_reset is not None and ts >= (truth.t_start + attitude_reset[0]) * 1e6:
            half = np.radians(attitude_reset[1]) / 2.0
            reset_rows.append((ts + 1000, ts, *q, np.cos(half), 0.0, 0.0, np.sin(half), 1,
                               *([0] * 7)))
        else:
            reset_rows.append((ts + 1000, ts, *q, 1.0, 0.0, 0.0, 0.0, 0, *([0] * 7)))
    w.add_many(aid, reset_rows)
    rid = w.subscribe('vehicle_angular_velocity')
    w.add_many(rid, [(ts + 500, ts, 0.0, 0.0, g) for ts in us(ta)])
    tl = truth.times(50.0, duration)
    lid = w.subscribe('vehicle_local_position')
    w.add_many(lid, [(ts + 2000, ts, 1, 1, 1, 1, *p, *truth.v_ned)
                     for ts, p in zip(us(tl), truth.position_ned(tl).tolist(), strict=True)])
    if mocap:
        tp = truth.times(50.0, duration)
        pid = w.subscribe('vehicle_mocap_odometry')
        rows = zip(us(tp), truth.position_ned(tp).tolist(), truth.q_ned_frd(tp).tolist(),
                   strict=True)
        if variant == 'v1.14':
            w.add_many(pid, [(ts + 4000, ts, *p, *q, 0.0, 0.0, 0.0, 1, 1) for ts, p, q in rows])
        else:
            w.add_many(pid, [(ts + 4000, ts, *p, *q, 0) for ts, p, q in rows])
    te = truth.times(20.0, duration)
    if esc == 'esc':
        eid = w.subscribe('esc_status')
        rows = []
        for ts in us(te):
            reports = []
            for i in range(8):
                current = float(i + 1) if i < 4 else 0.0
                reports.extend([ts, 0, 5000 + 100 * i, 16.0, current, 40.0, i, 0, 0, 0])
            rows.append((ts, 0, 4, 1, *reports))
        w.add_many(eid, rows)
    elif esc == 'battery':
        bid = w.subscribe('battery_status')
        w.add_many(bid, [(ts, 16.2, 16.1, 8.0) for ts in us(te)])
    if filler_hz:
        tf = us(truth.times(filler_hz, duration))
        for k in range(12):
            w.add_format(f'filler_{k}', ['uint64_t timestamp', 'float[48] values'])
            fid = w.subscribe(f'filler_{k}')
            w.add_many(fid, [(ts, *([float(k)] * 48)) for ts in tf])
    w.add_text(6, int((truth.t_start + 0.5) * 1e6), 'Takeoff detected')
    path.write_bytes(w.to_bytes())
    return path


# --- ArduPilot ---------------------------------------------------------------------------------

def ardupilot_bin(path: Path, *, duration: float = 4.0, imu_hz: float = 400.0,
                  mag_hz: float = 20.0, gps_hz: float | None = 5.0, imu: bool = True,
                  esc: str = 'esc', imu_jitter_s: float = 0.0, compass: bool = True,
                  truth: Truth = TRUTH) -> Path:
    """Write a DataFlash log of the simulated flight (ArduCopter 4.x message layouts).

    ``imu_jitter_s``: the IMU stamps scatter uniformly by up to this much
    (a logger scheduled at ``imu_hz``); ``compass=False``: MAG reads 0.
    """
    w = DataFlashWriter()
    w.define('PARM', 'QNf', 'TimeUS,Name,Value')
    w.define('MSG', 'QZ', 'TimeUS,Message')
    w.define('IMU', 'QBffffffIIf', 'TimeUS,I,GyrX,GyrY,GyrZ,AccX,AccY,AccZ,EG,EA,T')
    w.define('MAG', 'QBhhhhhhBI', 'TimeUS,I,MagX,MagY,MagZ,OfsX,OfsY,OfsZ,Health,S')
    w.define('GPS', 'QBBIHBCLLeffffB', 'TimeUS,I,Status,GMS,GWk,NSats,HDop,Lat,Lng,Alt,Spd,GCrs,'
                                       'VZ,Yaw,U')
    w.define('GPA', 'QBCCCCBIH', 'TimeUS,I,VDop,HAcc,VAcc,SAcc,VV,SMS,Delta')
    w.define('ATT', 'QccccCCCCB', 'TimeUS,DesRoll,Roll,DesPitch,Pitch,DesYaw,Yaw,ErrRP,ErrYaw,'
                                  'AEKF')
    w.define('XKF1', 'QBccCfffffffccc', 'TimeUS,C,Roll,Pitch,Yaw,VN,VE,VD,dPD,PN,PE,PD,GX,GY,GZ')
    w.define('RATE', 'Qfffffffff', 'TimeUS,RDes,R,ROut,PDes,P,POut,YDes,Y,YOut')
    w.define('ESC', 'QBffffcfcf', 'TimeUS,Instance,RPM,RawRPM,Volt,Curr,Temp,CTot,MotTemp,Err')
    w.define('BAT', 'QBfffffcf', 'TimeUS,Inst,Volt,VoltR,Curr,CurrTot,EnrgTot,Temp,Res')
    t0 = int(truth.t_start * 1e6)
    w.write('MSG', t0, 'ArduCopter V4.5.7 (2a3dc4b7)')
    w.write('MSG', t0, 'ChibiOS: 6a85082c')
    w.write('MSG', t0, 'CubeOrange 003C0034 30385109 30373837')
    for name, value in (('GPS_DELAY_MS', 0.0), ('GPS1_DELAY_MS', 220.0), ('COMPASS_DEC', 0.0),
                        ('COMPASS_AUTODEC', 1.0), ('INS_USE', 1.0)):
        w.write('PARM', t0, name, value)
    g = truth.yaw_rate
    if imu:
        t = truth.times(imu_hz, duration)
        t = t + np.random.default_rng(3).uniform(-imu_jitter_s, imu_jitter_s, len(t))
        rows = []
        for ts in us(t):
            rows.append((ts, 0, 0.0, 0.0, g, 0.0, 0.0, -G, 0, 0, 40.0))
            rows.append((ts + 10, 1, 9.0, 9.0, 9.0, 9.0, 9.0, 9.0, 0, 0, 40.0))   # instance 1
        w.write_many('IMU', rows)
    tm = truth.times(mag_hz, duration)
    mag_mg = np.round(truth.mag_frd_gauss(tm) * 1000.0 * compass).astype(int).tolist()
    w.write_many('MAG', [(ts, 0, *m, 10, 20, 30, 1, 0) for ts, m in zip(us(tm), mag_mg,
                                                                          strict=True)])
    if gps_hz:
        tg = truth.times(gps_hz, duration)
        lat, lon = truth.lat_lon(tg)
        alt = truth.alt0 - truth.position_ned(tg)[:, 2]
        vn, ve, vd = truth.v_ned
        speed, course = math.hypot(vn, ve), math.degrees(math.atan2(ve, vn)) % 360.0
        gps_rows, gpa_rows = [], []
        for ts, la, lo, al, tb in zip(us(tg), lat, lon, alt, tg, strict=True):
            gps_s = truth.utc_at_boot_s + tb - 315964800 + 18
            week, tow_ms = int(gps_s // 604800), int(round((gps_s % 604800) * 1000))
            gps_rows.append((ts, 0, 3, tow_ms, week, 14, 0.8, la, lo, al, speed, course, vd,
                             0.0, 1))
            gpa_rows.append((ts, 0, 1.1, 1.2, 1.8, 0.3, 1, tow_ms, 200))
        w.write_many('GPS', gps_rows)
        w.write_many('GPA', gpa_rows)
    ta = truth.times(50.0, duration)
    yaw_deg = np.degrees(truth.yaw(ta)) % 360.0
    w.write_many('ATT', [(ts, 0.0, 0.0, 0.0, 0.0, y, y, 0.0, 0.0, 1)
                         for ts, y in zip(us(ta), yaw_deg, strict=True)])
    w.write_many('RATE', [(ts, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, math.degrees(g), math.degrees(g),
                           0.0) for ts in us(ta)])
    tk = truth.times(25.0, duration)
    w.write_many('XKF1', [(ts, 0, 0.0, 0.0, y, *truth.v_ned, 0.0, *p, 0.0, 0.0, 0.0)
                          for ts, y, p in zip(us(tk), np.degrees(truth.yaw(tk)) % 360.0,
                                              truth.position_ned(tk).tolist(), strict=True)])
    te = truth.times(10.0, duration)
    if esc == 'esc':
        w.write_many('ESC', [(ts + i, i, 5000.0 + 100 * i, 0.0, 16.0, float(i + 1), 40.0, 0.0,
                              0.0, 0.0) for ts in us(te) for i in range(4)])
    else:
        w.write_many('BAT', [(ts, 0, 16.2, 16.3, 8.0, 0.0, 0.0, 30.0, 0.0) for ts in us(te)])
    path.write_bytes(w.to_bytes())
    return path


def ardupilot_33_bin(path: Path, *, duration: float = 4.0, truth: Truth = TRUTH) -> Path:
    """A DataFlash log in the layouts of ArduCopter 3.2/3.3-dev: ``TimeMS`` stamps [ms], GPS
    stamped in ``T`` (its ``TimeMS`` being the GPS time of week), EKF1, CURR in 10 mA units."""
    w = DataFlashWriter()
    w.define('PARM', 'Nf', 'Name,Value')
    w.define('IMU', 'Iffffff', 'TimeMS,GyrX,GyrY,GyrZ,AccX,AccY,AccZ')
    w.define('GPS', 'BIHBcLLeeEefI', 'Status,TimeMS,Week,NSats,HDop,Lat,Lng,RelAlt,Alt,Spd,GCrs,'
                                     'VZ,T')
    w.define('ATT', 'IccccCC', 'TimeMS,DesRoll,Roll,DesPitch,Pitch,DesYaw,Yaw')
    w.define('EKF1', 'IccCffffffccc', 'TimeMS,Roll,Pitch,Yaw,VN,VE,VD,PN,PE,PD,GX,GY,GZ')
    w.define('CURR', 'IhIhhhf', 'TimeMS,ThrOut,ThrInt,Volt,Curr,Vcc,CurrTot')
    w.write('PARM', 'COMPASS_DEC', 0.05)
    ms = [int(round(v * 1e3)) for v in truth.times(50.0, duration)]
    w.write_many('IMU', [(m, 0.0, 0.0, truth.yaw_rate, 0.0, 0.0, -G) for m in ms])
    tg = truth.times(5.0, duration)
    lat, lon = truth.lat_lon(tg)
    vn, ve, vd = truth.v_ned
    speed, course = math.hypot(vn, ve), math.degrees(math.atan2(ve, vn)) % 360.0
    w.write_many('GPS', [(3, 400_000_000 + int(round(t * 1e3)), 1813, 9, 1.1, la, lo, 10.0,
                          truth.alt0, speed, course, vd, int(round(t * 1e3)))
                         for t, la, lo in zip(tg, lat, lon, strict=True)])
    ta = truth.times(10.0, duration)
    w.write_many('ATT', [(int(round(t * 1e3)), 0.0, 0.0, 0.0, 0.0, 0.0, y)
                         for t, y in zip(ta, np.degrees(truth.yaw(ta)) % 360.0, strict=True)])
    w.write_many('EKF1', [(int(round(t * 1e3)), 0.0, 0.0, 0.0, *truth.v_ned, *p, 0.0, 0.0, 0.0)
                          for t, p in zip(ta, truth.position_ned(ta).tolist(), strict=True)])
    w.write_many('CURR', [(int(round(t * 1e3)), 0, 0, 1620, 800, 500, 0.0) for t in ta])
    path.write_bytes(w.to_bytes())
    return path
