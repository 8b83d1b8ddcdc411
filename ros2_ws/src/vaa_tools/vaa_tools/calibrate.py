"""Offline calibrations from a flight bag: the rotor-drag coefficient and the magnetometer.

Drag (paper Fig. 6, eq. 4): in still air the specific force reads
``a_xy = c a_z V_xy`` with V the body velocity, so the regression of
``a_x / a_z`` and ``a_y / a_z`` on the motion-capture body velocity
``V = R_v^T v`` (v differentiated from the mocap positions, R_v the mocap
attitude) is a line through about zero of slope c. Both axes share c; each
has its own intercept (accelerometer bias and tilt offsets over a_z). The
fit is made on 0.1 s means of both (the IMU noise and the differencing noise
of the 40 Hz mocap velocity average out; noise in the regressor would bias c
low) of the samples in flight
(``-a_z > 4 m/s^2`` and 0.3 m above the lowest mocap position); c's 95 %
interval is 1.96 Newey-West standard errors (Bartlett weights, 5 s of lags),
because the residuals of a shuttle are correlated over a leg.

Magnetometer (the ``commander``'s calibration of the paper): ``m = R^T B + h +
K i`` per axis, with R the mocap attitude, B the local field (NED), h the
hard iron (FRD) and K the 3 x 4 motor-current coefficients [T/A], fitted by
least squares on every magnetometer sample with ESC currents and a mocap
attitude (currents interpolated linearly, attitudes by slerp, onto the
magnetometer stamps). Without a mocap attitude, or with one that turns by less than 5 deg
(a ground run with the vehicle still and the throttle varied: ``vaa sim
--scenario motor_test``), R is constant, so only ``R^T B + h`` together and
K are fitted. 95 % intervals as for the drag.

Frames: FRD/NED inside (bags are FLU/ENU, converted with vaa_common.frames).
"""

from __future__ import annotations

import dataclasses
import math
from pathlib import Path

import numpy as np

from vaa_common.frames import enu_to_ned, flu_to_frd, q_enu_flu_to_q_ned_frd
from vaa_tools.evaluate import EvaluationError, quat_slerp, quat_to_matrix, read_messages

IMU_TOPIC = '/uav/imu'
MOCAP_TOPIC = '/uav/mocap/pose'
GPS_TOPIC = '/uav/gps/velocity'
MAG_TOPIC = '/uav/mag'
ESC_TOPIC = '/uav/esc'
THRUST_ACCEL_MIN = 4.0        # [m/s^2] in flight: -a_z above this
BIN = 0.1                     # [s] averaging of the drag samples
NW_LAG = 1.0                  # [s] Newey-West lags of the magnetometer fit
DRAG_NW_LAG = 5.0             # [s] of the drag fit: a shuttle's residuals repeat each leg
AIRBORNE = 0.3                # [m] above the lowest mocap position: in flight
ROTATION_MIN_DEG = 5.0        # [deg] less rotation than this: a ground run


class CalibrationError(Exception):
    """The bag lacks what a calibration needs (one line, naming it)."""


@dataclasses.dataclass(frozen=True)
class DragFit:
    """c of a_xy / a_z = c V_xy + b (paper eq. 4, Fig. 6)."""

    c: float                      # [s/m]
    c_std: float                  # [s/m] Newey-West standard error
    ci95: tuple[float, float]     # [s/m]
    intercept: tuple[float, float]  # [-] per axis
    r2: float                     # [-] of the fit
    residual_rms: float           # [-] of a_xy / a_z
    samples: int                  # 0.1 s means used
    v_body: np.ndarray            # (N, 2) [m/s] the regressors, for plots
    ratio: np.ndarray             # (N, 2) [-] a_xy / a_z
    t: np.ndarray | None = None   # (N,) [s since the Unix epoch] the means' times
    wind_ne: tuple[float, float] | None = None   # [m/s] fitted with c (GNSS), else None


@dataclasses.dataclass(frozen=True)
class MagFit:
    """m = R^T B + h + K i (FRD, tesla)."""

    field_ned: np.ndarray | None        # [T] B; None for a ground run
    hard_iron_frd: np.ndarray | None    # [T] h; None for a ground run
    offset_frd: np.ndarray              # [T] R^T B + h at the first sample
    coefficients: np.ndarray            # [T/A] (3, 4)
    coefficients_ci95: np.ndarray       # [T/A] (3, 4) half widths
    hard_iron_ci95: np.ndarray | None   # [T] half widths
    residual_rms: float                 # [T]
    samples: int
    with_attitude: bool


def _newey_west_cov_axes(x: np.ndarray, resid: np.ndarray, lags: int, axes: int
                         ) -> np.ndarray:
    """HAC covariance when the rows are ``axes`` stacked time series of equal length."""
    n = x.shape[0] // axes
    xtx_inv = np.linalg.inv(x.T @ x)
    u = x * resid[:, None]
    s = np.zeros((x.shape[1], x.shape[1]))
    parts = [u[k * n:(k + 1) * n] for k in range(axes)]
    for p in parts:
        s += p.T @ p
        for lag in range(1, lags + 1):
            w = 1.0 - lag / (lags + 1.0)
            g = p[lag:].T @ p[:-lag]
            s += w * (g + g.T)
    return xtx_inv @ s @ xtx_inv


def fit_drag(v_body: np.ndarray, ratio: np.ndarray, lags: int) -> DragFit:
    """Fit c and the two intercepts to ``ratio = c v_body + b`` (both (N, 2))."""
    n = len(v_body)
    if n < 20:
        raise CalibrationError(f'only {n} samples in flight; fly for longer')
    x = np.zeros((2 * n, 3))
    x[:n, 0], x[n:, 0] = v_body[:, 0], v_body[:, 1]
    x[:n, 1] = 1.0
    x[n:, 2] = 1.0
    theta, fit = _solve_drag(x, ratio, lags, (1, 2), v_body)
    return fit


def _solve_drag(x: np.ndarray, ratio: np.ndarray, lags: int, intercepts: tuple[int, int],
                v_body: np.ndarray) -> tuple[np.ndarray, DragFit]:
    """Least squares of ``ratio`` (both axes stacked) on the columns ``x``, c in column 0.

    Returns the solution and the DragFit: c, its Newey-West std and 95 % interval, the
    intercepts (columns ``intercepts``), R^2 and the residual RMS.
    """
    y = np.concatenate([ratio[:, 0], ratio[:, 1]])
    theta, *_ = np.linalg.lstsq(x, y, rcond=None)
    resid = y - x @ theta
    cov = _newey_west_cov_axes(x, resid, lags, 2)
    std = float(math.sqrt(max(cov[0, 0], 0.0)))
    c = float(theta[0])
    ss_tot = float(np.sum((y - y.mean()) ** 2))
    r2 = 1.0 - float(resid @ resid) / ss_tot if ss_tot > 0.0 else math.nan
    return theta, DragFit(c, std, (c - 1.96 * std, c + 1.96 * std),
                          (float(theta[intercepts[0]]), float(theta[intercepts[1]])), r2,
                          float(np.sqrt(np.mean(resid ** 2))), len(v_body), v_body, ratio)


def fit_drag_in_wind(v_body: np.ndarray, r_t: np.ndarray, ratio: np.ndarray, lags: int
                     ) -> tuple[DragFit, tuple[float, float]]:
    """Fit c, the wind and the intercepts to ``ratio = c R^T (v - W) + b`` (outdoors, GNSS).

    ``v_body`` (N, 2) is the ground velocity in body axes ``R^T v`` (x, y), ``r_t``
    (N, 2, 2) the x, y rows and north, east columns of ``R^T``, ``ratio`` (N, 2). The
    wind W (north, east, constant over the flight) enters as ``c W``: the fit is linear in
    (c, c W_n, c W_e, b_x, b_y), and turns of the heading separate the wind from the
    intercepts. Returns the fit and the wind [m/s].
    """
    n = len(v_body)
    if n < 20:
        raise CalibrationError(f'only {n} samples in flight; fly for longer')
    x = np.zeros((2 * n, 5))
    for axis in range(2):
        rows = slice(axis * n, (axis + 1) * n)
        x[rows, 0] = v_body[:, axis]
        x[rows, 1] = -r_t[:, axis, 0]
        x[rows, 2] = -r_t[:, axis, 1]
        x[rows, 3 + axis] = 1.0
    theta, fit = _solve_drag(x, ratio, lags, (3, 4), v_body)
    c = fit.c
    wind = (float(theta[1] / c), float(theta[2] / c)) if c != 0.0 else (math.nan, math.nan)
    return fit, wind


def _poses(bag: Path) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(t [s], position NED (N, 3), q_ned_frd (N, 4)) of the mocap poses."""
    rows = read_messages(bag, MOCAP_TOPIC, 'geometry_msgs/msg/PoseStamped')
    t = np.array([s for s, _ in rows]) * 1e-9
    p_ned = np.array([enu_to_ned((m.pose.position.x, m.pose.position.y, m.pose.position.z))
                      for _, m in rows])
    q = np.array([q_enu_flu_to_q_ned_frd((m.pose.orientation.w, m.pose.orientation.x,
                                          m.pose.orientation.y, m.pose.orientation.z))
                  for _, m in rows])
    return t, p_ned, q


def _need(bag: Path, topic: str, what: str) -> list:
    try:
        return read_messages(bag, topic)
    except EvaluationError as exc:
        raise CalibrationError(f'{exc}; {what}') from None


def _has(bag: Path, topic: str) -> bool:
    from vaa_bag import BagError, read_metadata
    try:
        info = read_metadata(bag)
    except BagError as exc:
        raise CalibrationError(str(exc)) from None
    return any(t['topic_metadata']['name'] == topic and t.get('message_count', 1)
               for t in info.get('topics_with_message_count', []))


def calibrate_drag(bag: str | Path) -> DragFit:
    """The drag fit of a bag: motion capture (still air), else GNSS (the wind fitted too).

    With /uav/mocap/pose: the mocap body velocity (this module's docstring). Without
    it, with /uav/gps/velocity (an imported PX4 or ArduPilot log, an outdoor flight):
    :func:`calibrate_drag_gnss`.
    """
    bag = Path(bag)
    if not _has(bag, MOCAP_TOPIC) and _has(bag, GPS_TOPIC):
        return calibrate_drag_gnss(bag)[0]
    imu = _need(bag, IMU_TOPIC, 'the drag fit needs the accelerometer (sensor_msgs/Imu)')
    _need(bag, MOCAP_TOPIC, 'the drag fit needs the motion-capture pose (or the GNSS '
                            'velocity, /uav/gps/velocity) for the velocity')
    t_p, p, q = _poses(bag)
    if len(t_p) < 10:
        raise CalibrationError(f'{bag}: only {len(t_p)} mocap poses')
    # velocity by central differences of the 40 Hz positions, attitude at the same stamps
    v = np.gradient(p, t_p, axis=0)
    r = quat_to_matrix(q)
    v_body = np.einsum('nji,nj->ni', r, v)
    t_i = np.array([s for s, _ in imu]) * 1e-9
    height = np.interp(t_i, t_p, p[:, 2].max() - p[:, 2])        # above the lowest point
    a = np.array([flu_to_frd((m.linear_acceleration.x, m.linear_acceleration.y,
                              m.linear_acceleration.z)) for _, m in imu])
    flying = ((-a[:, 2] > THRUST_ACCEL_MIN) & (t_i >= t_p[0]) & (t_i <= t_p[-1])
              & (height > AIRBORNE))
    if flying.sum() < 1000:
        raise CalibrationError(f'{bag}: the vehicle is in flight for {flying.sum() / 200:.1f} s '
                               f'only ({AIRBORNE} m up, -a_z > {THRUST_ACCEL_MIN} m/s^2); '
                               'the drag fit needs at least 5 s of flight')
    t_i, a = t_i[flying], a[flying]
    bins = np.floor((t_i - t_i[0]) / BIN).astype(int)
    counts = np.bincount(bins)
    keep = counts >= 0.8 * counts.max()                  # whole bins only
    mean_t = np.bincount(bins, t_i) / np.maximum(counts, 1)
    per_bin = np.maximum(counts, 1)[:, None]
    ratio = np.column_stack([np.bincount(bins, a[:, 0] / a[:, 2]),
                             np.bincount(bins, a[:, 1] / a[:, 2])]) / per_bin
    # the mocap velocity averaged over the same bins (its differencing noise would
    # attenuate c: errors in the regressor), interpolated where a bin has no pose
    pbin = np.floor((t_p - t_i[0]) / BIN).astype(int)
    inside = (pbin >= 0) & (pbin < len(counts))
    pcount = np.bincount(pbin[inside], minlength=len(counts))
    vb = np.column_stack([np.interp(mean_t, t_p, v_body[:, k]) for k in range(2)])
    for k in range(2):
        sums = np.bincount(pbin[inside], v_body[inside, k], minlength=len(counts))
        vb[:, k] = np.where(pcount > 0, sums / np.maximum(pcount, 1), vb[:, k])
    fit = fit_drag(vb[keep], ratio[keep], int(round(DRAG_NW_LAG / BIN)))
    return dataclasses.replace(fit, t=mean_t[keep])


def calibrate_drag_gnss(bag: str | Path) -> tuple[DragFit, tuple[float, float]]:
    """The drag fit of an outdoor flight: (fit, wind north/east [m/s]).

    The estimator is replayed on the bag with GNSS aiding (vaa_estimator.ros_replay):
    its ground velocity v2 (the GNSS velocity, delay-compensated and smoothed at the IMU
    rate) and attitude R give the body ground velocity ``R^T v``; the specific force and
    it are averaged over 0.1 s bins in flight (``-a_z > 4 m/s^2`` and 1 m above the lowest
    GNSS height, or moving faster than 1 m/s); :func:`fit_drag_in_wind` fits c with a
    constant wind. Fly turns and legs in several headings: in a steady hover c and the
    wind cannot be told apart (docs/ESTIMATOR.md).
    """
    import tempfile

    from vaa_estimator.ros_replay import ReplayError, replay
    from vaa_tools.evaluate import load_estimates

    bag = Path(bag)
    imu = _need(bag, IMU_TOPIC, 'the drag fit needs the accelerometer (sensor_msgs/Imu)')
    with tempfile.TemporaryDirectory(prefix='vaa_calibrate_') as tmp:
        try:
            replay(bag, Path(tmp) / 'est', {}, aiding='gps')
        except ReplayError as exc:
            raise CalibrationError(f'the GNSS replay failed: {exc}') from None
        est = load_estimates(Path(tmp) / 'est')
    ok = est.initialized & est.inertial_aiding & np.all(np.isfinite(est.q_ned_frd), axis=1)
    t_e, q, v = est.t[ok], est.q_ned_frd[ok], est.velocity_world_ned[ok]
    if len(t_e) < 200:
        raise CalibrationError(f'{bag}: the estimator was aided by GNSS for {len(t_e)} samples '
                               'only')
    t_i = np.array([s for s, _ in imu]) * 1e-9
    a = np.array([flu_to_frd((m.linear_acceleration.x, m.linear_acceleration.y,
                              m.linear_acceleration.z)) for _, m in imu])
    idx = np.clip(np.searchsorted(t_e, t_i), 0, len(t_e) - 1)
    near = np.abs(t_e[idx] - t_i) < 0.01
    r = quat_to_matrix(q[idx])
    v_i = v[idx]
    v_b = np.einsum('nji,nj->ni', r, v_i)
    height = np.zeros(len(t_i))
    try:
        fixes = read_messages(bag, '/uav/gps/fix', 'sensor_msgs/msg/NavSatFix')
        t_f = np.array([s for s, _ in fixes]) * 1e-9
        alt = np.array([m.altitude for _, m in fixes])
        good = np.isfinite(alt)
        if good.sum() > 2:
            height = np.interp(t_i, t_f[good], alt[good] - np.min(alt[good]))
    except EvaluationError:
        pass
    moving = np.linalg.norm(v_i[:, :2], axis=1) > 1.0
    flying = near & (-a[:, 2] > THRUST_ACCEL_MIN) & ((height > 1.0) | moving)
    if flying.sum() < 1000:
        raise CalibrationError(f'{bag}: the vehicle is in flight for {flying.sum() / 200:.1f} s '
                               'only (1 m up or faster than 1 m/s, -a_z > 4 m/s^2); the drag '
                               'fit needs at least 5 s of flight')
    t_i, a, v_b, r = t_i[flying], a[flying], v_b[flying], r[flying]
    bins = np.floor((t_i - t_i[0]) / BIN).astype(int)
    counts = np.bincount(bins)
    keep = counts >= 0.5 * counts.max()
    per_bin = np.maximum(counts, 1)

    def mean(values: np.ndarray) -> np.ndarray:
        return np.bincount(bins, values) / per_bin

    ratio = np.column_stack([mean(a[:, 0] / a[:, 2]), mean(a[:, 1] / a[:, 2])])
    vb = np.column_stack([mean(v_b[:, 0]), mean(v_b[:, 1])])
    r_t = np.stack([np.column_stack([mean(r[:, 0, 0]), mean(r[:, 1, 0])]),      # R^T x row
                    np.column_stack([mean(r[:, 0, 1]), mean(r[:, 1, 1])])], axis=1)
    fit, wind = fit_drag_in_wind(vb[keep], r_t[keep], ratio[keep],
                                 int(round(DRAG_NW_LAG / BIN)))
    return dataclasses.replace(fit, t=(np.bincount(bins, t_i) / per_bin)[keep],
                               wind_ne=wind), wind


def fit_mag(m: np.ndarray, currents: np.ndarray, r: np.ndarray | None, lags: int) -> MagFit:
    """Least squares of m = R^T B + h + K i; r (N, 3, 3) or None for a ground run."""
    n = len(m)
    rows_per_axis = []
    for k in range(3):
        cols = []
        if r is not None:
            cols.append(r[:, :, k])                       # (R^T B)_k = sum_j R_jk B_j
        e = np.zeros((n, 3))
        e[:, k] = 1.0
        cols.append(e)                                    # h_k (or the whole offset)
        kc = np.zeros((n, 12))
        kc[:, 4 * k:4 * k + 4] = currents
        cols.append(kc)
        rows_per_axis.append(np.hstack(cols))
    x = np.vstack(rows_per_axis)
    y = np.concatenate([m[:, 0], m[:, 1], m[:, 2]])
    scale = 1e6                                           # microtesla: better conditioned
    theta, *_ = np.linalg.lstsq(x, y * scale, rcond=None)
    resid = y * scale - x @ theta
    cov = _newey_west_cov_axes(x, resid, lags, 3)
    half = 1.96 * np.sqrt(np.maximum(np.diag(cov), 0.0)) / scale
    theta = theta / scale
    off = 3 if r is not None else 0
    k_coef = theta[off + 3:off + 15].reshape(3, 4)
    k_ci = half[off + 3:off + 15].reshape(3, 4)
    if r is not None:
        field, hard, hard_ci = theta[:3], theta[3:6], half[3:6]
        offset = r[0].T @ field + hard
    else:
        field = hard = hard_ci = None
        offset = theta[:3]
    return MagFit(field, hard, offset, k_coef, k_ci, hard_ci,
                  float(np.sqrt(np.mean(resid ** 2))) / scale, n, r is not None)


def calibrate_mag_current(bag: str | Path) -> MagFit:
    """The magnetometer fit of a bag with /uav/mag, /uav/esc and (optionally) the mocap."""
    bag = Path(bag)
    mag = _need(bag, MAG_TOPIC, 'the fit needs the magnetometer (sensor_msgs/MagneticField)')
    esc = _need(bag, ESC_TOPIC, 'the fit needs the ESC currents (vaa_msgs/EscStatus)')
    t_m = np.array([s for s, _ in mag]) * 1e-9
    m = np.array([flu_to_frd((f.magnetic_field.x, f.magnetic_field.y, f.magnetic_field.z))
                  for _, f in mag])
    t_e = np.array([s for s, _ in esc]) * 1e-9
    cur = np.array([tuple(e.current) for _, e in esc], dtype=float)
    if cur.ndim != 2 or cur.shape[1] != 4:
        raise CalibrationError(f'{bag}: {ESC_TOPIC} must carry 4 motor currents')
    inside = (t_m >= t_e[0]) & (t_m <= t_e[-1])
    r = None
    try:
        t_p, _, q = _poses(bag)
    except EvaluationError:
        t_p = None
    if t_p is not None:
        inside &= (t_m >= t_p[0]) & (t_m <= t_p[-1])
    t_m, m = t_m[inside], m[inside]
    if len(t_m) < 100:
        raise CalibrationError(f'{bag}: only {len(t_m)} magnetometer samples with currents')
    i = np.column_stack([np.interp(t_m, t_e, cur[:, k]) for k in range(4)])
    if np.ptp(i, axis=0).max() < 0.5:
        raise CalibrationError(f'{bag}: the motor currents hardly vary (< 0.5 A); run the '
                               'motors through their throttle range')
    if t_p is not None:                 # slerp between the poses around each mag stamp
        hi = np.clip(np.searchsorted(t_p, t_m), 1, len(t_p) - 1)
        frac = (t_m - t_p[hi - 1]) / np.maximum(t_p[hi] - t_p[hi - 1], 1e-9)
        r = quat_to_matrix(quat_slerp(q[hi - 1], q[hi], np.clip(frac, 0.0, 1.0)))
        # still (a ground run): B and h cannot be told apart, fit their sum instead
        turned = np.degrees(np.arccos(np.clip((np.einsum('nij,ij->n', r, r[0]) - 1.0) / 2.0,
                                              -1.0, 1.0)))
        if turned.max() < ROTATION_MIN_DEG:
            r = None
    return fit_mag(m, i, r, lags=max(1, int(round(NW_LAG * len(t_m) / (t_m[-1] - t_m[0])))))


def drag_yaml(fit: DragFit) -> str:
    """The av_estimator parameters of a drag fit (vaa replay --params / the node's file)."""
    return ('# vaa calibrate drag: c of eq. 4 with its standard error (Newey-West); the\n'
            '# estimator replaces c by its online estimate only once that is more certain.\n'
            'av_estimator:\n  ros__parameters:\n'
            f'    drag_coefficient: {fit.c:.6g}\n'
            f'    drag_coefficient_std: {max(fit.c_std, 1e-6):.3g}\n')


def mag_yaml(fit: MagFit) -> str:
    """The av_estimator parameters of a magnetometer fit."""
    coef = ', '.join(f'{v:.6g}' for v in fit.coefficients.ravel())
    hard = fit.hard_iron_frd if fit.hard_iron_frd is not None else np.zeros(3)
    note = ('' if fit.hard_iron_frd is not None else
            '# ground run: no attitude, so the hard iron could not be told from the field;\n'
            '# it is left at 0 (the in-flight calibration on the mocap learns it).\n')
    return ('# vaa calibrate mag-current: m = R^T B + h + K i (FRD, tesla)\n' + note +
            'av_estimator:\n  ros__parameters:\n'
            f'    mag_hard_iron: [{", ".join(f"{v:.6g}" for v in hard)}]\n'
            f'    mag_current_coefficients: [{coef}]\n')
