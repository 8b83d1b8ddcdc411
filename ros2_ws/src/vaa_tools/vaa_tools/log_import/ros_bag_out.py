"""FlightLog -> a rosbag2 MCAP bag (vaa_bag.BagWriter) with the topics vaa replay reads.

The ROS boundary of the import: messages are packed to CDR with
:class:`vaa_common.ros_cdr.CdrPacker` (no rclpy message objects), frames
converted by :mod:`vaa_common.frames` (the one module that does it): world
NED -> ``map`` ENU, body FRD -> ``base_link`` FLU, ``q_ned_frd`` ->
``q_enu_flu`` (quaternions one by one; the vector maps, being linear, as
the matrices their own functions give on the basis, for whole arrays).
Every header stamp is the log's own time (boot time [ns]) and every
message is logged at its header stamp; the messages are written in stamp
order across topics, so readers in stored order see them sorted.

| topic | type |
|---|---|
| /uav/imu | sensor_msgs/Imu (FLU; no orientation: covariance[0] = -1) |
| /uav/mag | sensor_msgs/MagneticField (FLU, T) |
| /uav/gps/velocity | geometry_msgs/TwistWithCovarianceStamped (map ENU; 3-D fixes only) |
| /uav/gps/fix | sensor_msgs/NavSatFix |
| /uav/esc | vaa_msgs/EscStatus |
| /uav/mocap/pose | geometry_msgs/PoseStamped (map ENU) |
| /reference/odom | nav_msgs/Odometry (pose map ENU, twist base_link FLU) |
"""

from __future__ import annotations

from collections.abc import Callable, Iterable
from pathlib import Path

import numpy as np

from vaa_bag import BagWriter
from vaa_common.frames import frd_to_flu, ned_to_enu, q_ned_frd_to_q_enu_flu
from vaa_common.ros_cdr import CdrPacker
from vaa_common.rotations import rotation_matrix
from vaa_tools.log_import.flight_log import FIX_3D, FlightLog, FloatArray

BODY_FRAME = 'base_link'
WORLD_FRAME = 'map'
GPS_FRAME = 'gps'

#: topic -> message type, in the contract's order.
TOPICS: dict[str, str] = {
    '/uav/imu': 'sensor_msgs/msg/Imu',
    '/uav/mag': 'sensor_msgs/msg/MagneticField',
    '/uav/gps/velocity': 'geometry_msgs/msg/TwistWithCovarianceStamped',
    '/uav/gps/fix': 'sensor_msgs/msg/NavSatFix',
    '/uav/esc': 'vaa_msgs/msg/EscStatus',
    '/uav/mocap/pose': 'geometry_msgs/msg/PoseStamped',
    '/reference/odom': 'nav_msgs/msg/Odometry',
}
#: sensor_msgs/NavSatStatus and NavSatFix constants (the message package is not imported here).
STATUS_NO_FIX, STATUS_FIX, SERVICE_GPS = -1, 0, 1
COVARIANCE_TYPE_UNKNOWN, COVARIANCE_TYPE_DIAGONAL_KNOWN = 0, 2

_ZERO9 = (0.0,) * 9
_ZERO36 = (0.0,) * 36
_NO_ORIENTATION = (0.0, 0.0, 0.0, 1.0, -1.0) + (0.0,) * 8     # quaternion + covariance[9]


def stamps_ns(t_s: FloatArray) -> np.ndarray:
    """Boot time [s] -> integer nanoseconds (rounded)."""
    return np.round(np.asarray(t_s, dtype=np.float64) * 1e9).astype(np.int64)


def _xyzw(q_wxyz: FloatArray) -> tuple[float, float, float, float]:
    """A numpy quaternion (w, x, y, z) in the ROS field order (x, y, z, w)."""
    return float(q_wxyz[1]), float(q_wxyz[2]), float(q_wxyz[3]), float(q_wxyz[0])


def _linear_map(convert: Callable[[FloatArray], FloatArray]) -> FloatArray:
    """The matrix of one of vaa_common.frames' vector maps (linear), from its basis images."""
    return np.column_stack([convert(e) for e in np.eye(3)])


#: FRD -> FLU and NED -> ENU as matrices: frames' own functions, applied to all rows at once.
_FLU_OF_FRD = _linear_map(frd_to_flu)
_ENU_OF_NED = _linear_map(ned_to_enu)


def _flu(rows: FloatArray) -> list[list[float]]:
    return (np.asarray(rows, dtype=np.float64).reshape(-1, 3) @ _FLU_OF_FRD.T).tolist()


def _enu(rows: FloatArray) -> list[list[float]]:
    return (np.asarray(rows, dtype=np.float64).reshape(-1, 3) @ _ENU_OF_NED.T).tolist()


def _q_enu_flu(rows: FloatArray) -> list[tuple[float, float, float, float]]:
    return [_xyzw(q_ned_frd_to_q_enu_flu(q)) for q in rows]


class _Encoder:
    """The compiled packers of every topic."""

    def __init__(self) -> None:
        body, world = {'header.frame_id': BODY_FRAME}, {'header.frame_id': WORLD_FRAME}
        self.imu = CdrPacker(TOPICS['/uav/imu'], body)
        self.mag = CdrPacker(TOPICS['/uav/mag'], body)
        self.velocity = CdrPacker(TOPICS['/uav/gps/velocity'], world)
        self.fix = CdrPacker(TOPICS['/uav/gps/fix'], {'header.frame_id': GPS_FRAME})
        self.esc = CdrPacker(TOPICS['/uav/esc'], {'header.frame_id': ''})
        self.pose = CdrPacker(TOPICS['/uav/mocap/pose'], world)
        self.odom = CdrPacker(TOPICS['/reference/odom'], {'header.frame_id': WORLD_FRAME,
                                                           'child_frame_id': BODY_FRAME})


def _stamp_parts(ns: np.ndarray) -> Iterable[tuple[int, int]]:
    sec, nsec = np.divmod(ns, 1_000_000_000)
    return zip(sec.tolist(), nsec.tolist(), strict=True)


def encode(log: FlightLog) -> dict[str, tuple[np.ndarray, list[bytes]]]:
    """Serialise every stream of ``log``: topic -> (stamps [ns], CDR messages), where data."""
    enc = _Encoder()
    out: dict[str, tuple[np.ndarray, list[bytes]]] = {}
    imu = log.imu
    ns = stamps_ns(imu.t_s)
    out['/uav/imu'] = (ns, [
        enc.imu.pack((s, n, *_NO_ORIENTATION, *w, *_ZERO9, *a, *_ZERO9))
        for (s, n), w, a in zip(_stamp_parts(ns), _flu(imu.gyro_frd), _flu(imu.accel_frd),
                                strict=True)])
    if log.mag is not None:
        ns = stamps_ns(log.mag.t_s)
        out['/uav/mag'] = (ns, [enc.mag.pack((s, n, *m, *_ZERO9))
                                for (s, n), m in zip(_stamp_parts(ns), _flu(log.mag.field_frd),
                                                     strict=True)])
    if log.gps is not None:
        out.update(_gps(enc, log))
    if log.esc is not None:
        esc = log.esc
        ns = stamps_ns(esc.t_s)
        values = np.column_stack([esc.current_a, esc.rpm, esc.voltage_v])
        values = np.nan_to_num(values, nan=0.0, posinf=0.0, neginf=0.0).tolist()
        out['/uav/esc'] = (ns, [enc.esc.pack((s, n, *v))
                                for (s, n), v in zip(_stamp_parts(ns), values, strict=True)])
    if log.mocap is not None:
        pose = log.mocap
        ns = stamps_ns(pose.t_s)
        out['/uav/mocap/pose'] = (ns, [
            enc.pose.pack((s, n, *p, *q))
            for (s, n), p, q in zip(_stamp_parts(ns), _enu(pose.position_ned),
                                    _q_enu_flu(pose.q_ned_frd), strict=True)])
    if log.reference is not None:
        out['/reference/odom'] = _reference(enc, log)
    return out


def _gps(enc: _Encoder, log: FlightLog) -> dict[str, tuple[np.ndarray, list[bytes]]]:
    gps = log.gps
    assert gps is not None
    out: dict[str, tuple[np.ndarray, list[bytes]]] = {}
    usable = gps.velocity_usable
    if usable.any():
        ns = stamps_ns(gps.t_s[usable])
        variance = np.nan_to_num(gps.speed_accuracy[usable] ** 2, nan=0.0).tolist()
        msgs = []
        for (s, n), v, var in zip(_stamp_parts(ns), _enu(gps.v_ned[usable]), variance,
                                  strict=True):
            cov = [0.0] * 36
            cov[0] = cov[7] = cov[14] = var
            msgs.append(enc.velocity.pack((s, n, *v, 0.0, 0.0, 0.0, *cov)))
        out['/uav/gps/velocity'] = (ns, msgs)
    ns = stamps_ns(gps.t_s)
    status = np.where(gps.fix_type >= FIX_3D, STATUS_FIX, STATUS_NO_FIX).tolist()
    known = np.isfinite(gps.eph) & np.isfinite(gps.epv)
    h2 = np.nan_to_num(gps.eph ** 2, nan=0.0).tolist()
    v2 = np.nan_to_num(gps.epv ** 2, nan=0.0).tolist()
    rows = zip(_stamp_parts(ns), status, gps.lat_deg.tolist(), gps.lon_deg.tolist(),
               gps.alt_m.tolist(), h2, v2, known.tolist(), strict=True)
    out['/uav/gps/fix'] = (ns, [
        enc.fix.pack((s, n, st, SERVICE_GPS, lat, lon, alt, eh, 0.0, 0.0, 0.0, eh, 0.0, 0.0,
                      0.0, ev, COVARIANCE_TYPE_DIAGONAL_KNOWN if ok else COVARIANCE_TYPE_UNKNOWN))
        for (s, n), st, lat, lon, alt, eh, ev, ok in rows])
    return out


def _reference(enc: _Encoder, log: FlightLog) -> tuple[np.ndarray, list[bytes]]:
    ref = log.reference
    assert ref is not None
    ns = stamps_ns(ref.t_s)
    v_frd = [rotation_matrix(q).T @ v for q, v in zip(ref.q_ned_frd, ref.v_ned, strict=True)]
    rows = zip(_stamp_parts(ns), _enu(ref.position_ned), _q_enu_flu(ref.q_ned_frd),
               _flu(np.asarray(v_frd).reshape(-1, 3)), _flu(ref.omega_frd), strict=True)
    return ns, [enc.odom.pack((s, n, *p, *q, *_ZERO36, *v, *w, *_ZERO36))
                for (s, n), p, q, v, w in rows]


def write_bag(log: FlightLog, path: str | Path, custom_data: dict[str, str],
              progress: Callable[[float], None] | None = None) -> dict[str, int]:
    """Write ``log`` as a bag at ``path`` (must not exist).

    Args:
        log: The (windowed, checked) flight log.
        path: The bag directory to create.
        custom_data: metadata.yaml ``custom_data`` (strings).
        progress: Called with the fraction written (0-1).

    Returns:
        Messages written per topic.

    Raises:
        vaa_bag.BagError: The bag cannot be created or written.
    """
    encoded = encode(log)
    topics = list(encoded)
    stamps = np.concatenate([encoded[t][0] for t in topics])
    which = np.concatenate([np.full(len(encoded[t][0]), i) for i, t in enumerate(topics)])
    order = np.argsort(stamps, kind='stable')
    messages = [encoded[t][1] for t in topics]
    position = np.concatenate([np.arange(len(encoded[t][0])) for t in topics])
    total = len(order)
    step = max(total // 100, 1)
    with BagWriter(path, custom_data=custom_data) as bag:
        for topic in TOPICS:
            if topic in encoded:
                bag.add_topic(topic, TOPICS[topic])
        write = bag.write
        for k, (i, j, ns) in enumerate(zip(which[order].tolist(), position[order].tolist(),
                                           stamps[order].tolist(), strict=True)):
            write(topics[i], messages[i][j], ns)
            if progress is not None and k % step == 0:
                progress(k / total)
    return {t: len(encoded[t][0]) for t in TOPICS if t in encoded}
