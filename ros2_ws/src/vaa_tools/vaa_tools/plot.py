"""``vaa plot``: the paper's figures, and what a tuner needs beyond them, from any flight bag.

Works on a live recording, a ``vaa sim`` bag or a ``vaa replay`` output. Each
figure needs some topics; a bag without one of them skips that figure with one
line naming the topic. Figures (PNG, named after the paper's where it has one):

- ``fig6_drag``: ``a_xy / a_z`` against the mocap body velocity with the
  fitted c and its 95 % band (the fit of ``vaa calibrate drag``); measured
  against drag-computed body velocity. Needs ``/uav/imu``, ``/uav/mocap/pose``.
- ``fig7_attitude``: roll, pitch, yaw of the estimate, the motion capture,
  the autopilot's own estimate (``/reference/odom`` of an imported flight,
  dashed, "autopilot estimate (reference)": a reference, not truth) and the
  truth. Needs the estimator state.
- ``fig8_velocity``: the 200 Hz inertial velocity estimate against the 40 Hz
  mocap velocity and/or the autopilot's ground velocity (dashed). Needs the
  estimator state and ``/uav/velocity/measured`` or ``/reference/odom``.
- ``fig9_tracking``: desired (the controller's V_d) against estimated
  velocity, and yaw. Needs the estimator state and ``/uav/control/status``.
- ``wind``, ``biases``, ``health`` (innovations, filter disagreement, status
  and observability flags), ``drag_coefficient`` (the online c with its
  standard deviation): the estimator state, against truth where there is one.
- ``saturation``: commanded thrust and tilt, the controller's saturation
  flags (``/uav/control/status``); ``imu``: the raw gyroscope and
  accelerometer, FRD (``/uav/imu``).

Every time axis is seconds since the bag's first message, with the
ground-station FSM states (``/gs/fsm/state``) as shaded bands. Angles are Euler
angles (ZYX: yaw, pitch, roll) in plots only. Truth comes from ``/sim/truth``
in the bag itself or in ``--truth BAG``, the reference from the bag itself or,
when it has none, from the ``--truth`` bag (e.g. the imported flight a ``vaa
replay`` output was made from). Frames: NED/FRD as the estimator's; the
sensor messages (FLU/ENU) are converted with ``vaa_common.frames``; the
reference's body ground velocity is turned into NED by its own attitude.
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Callable
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np
from rosbags.highlevel import AnyReader, AnyReaderError
from rosbags.rosbag2 import ReaderError
from rosbags.serde import SerdeError

from vaa_common.frames import FrameError, enu_to_ned, flu_to_frd, q_enu_flu_to_q_ned_frd
from vaa_tools.calibrate import CalibrationError, DragFit, calibrate_drag
from vaa_tools.evaluate import quat_normalize, quat_to_euler_zyx, quat_to_matrix

if TYPE_CHECKING:
    from matplotlib.figure import Figure

EST = '/uav/estimator/state'
TRUTH = '/sim/truth'
IMU = '/uav/imu'
MOCAP = '/uav/mocap/pose'
VELOCITY = '/uav/velocity/measured'
STATUS = '/uav/control/status'
SETPOINT = '/uav/setpoint'
FSM = '/gs/fsm/state'
#: The autopilot's own estimate in an imported flight bag (nav_msgs/Odometry).
REFERENCE = '/reference/odom'
REFERENCE_LABEL = 'autopilot estimate (reference)'

_NS = 1_000_000_000


class PlotError(Exception):
    """The bag cannot be read at all (one line)."""


def _v(m: Any) -> tuple[float, float, float]:
    return (m.x, m.y, m.z)


def _q(m: Any) -> tuple[float, float, float, float]:
    return (m.w, m.x, m.y, m.z)


def _q_ned_frd(m: Any) -> tuple[float, ...]:
    """A REP 103 orientation as q_ned_frd; NaN when it is not a rotation."""
    try:
        return tuple(q_enu_flu_to_q_ned_frd(_q(m)).tolist())
    except FrameError:
        return (math.nan,) * 4


#: topic -> column name -> getter on the rosbags message (NED/FRD values)
COLUMNS: dict[str, dict[str, Callable[[Any], Any]]] = {
    EST: {
        'q': lambda m: _q(m.attitude), 'v_ned': lambda m: _v(m.velocity_world),
        'v_body': lambda m: _v(m.velocity_body), 'wind': lambda m: _v(m.wind_world),
        'gyro_bias': lambda m: _v(m.gyro_bias), 'accel_bias': lambda m: _v(m.accel_bias),
        'c': lambda m: m.drag_coefficient, 'c_std': lambda m: m.drag_coefficient_std,
        'innov_body': lambda m: m.velocity_innovation_body,
        'innov_world': lambda m: m.velocity_innovation_world,
        'innov_mag': lambda m: m.mag_innovation,
        'disagreement': lambda m: m.filter_disagreement, 'status': lambda m: m.status,
        'aiding': lambda m: m.inertial_aiding, 'initialized': lambda m: m.initialized,
        'drag_known': lambda m: m.drag_known, 'wind_observable': lambda m: m.wind_observable,
        'accel_bias_observable': lambda m: m.accel_bias_observable,
    },
    TRUTH: {
        'q': lambda m: _q(m.attitude), 'v_ned': lambda m: _v(m.velocity),
        'wind': lambda m: _v(m.wind), 'gyro_bias': lambda m: _v(m.gyro_bias),
        'accel_bias': lambda m: _v(m.accel_bias), 'c': lambda m: m.drag_coefficient,
    },
    IMU: {
        'gyro': lambda m: tuple(flu_to_frd(_v(m.angular_velocity)).tolist()),
        'accel': lambda m: tuple(flu_to_frd(_v(m.linear_acceleration)).tolist()),
    },
    MOCAP: {
        'q': lambda m: tuple(q_enu_flu_to_q_ned_frd(_q(m.pose.orientation)).tolist()),
        'p_ned': lambda m: tuple(enu_to_ned(_v(m.pose.position)).tolist()),
    },
    VELOCITY: {
        'v_ned': lambda m: _v(m.velocity_world), 'valid': lambda m: m.world_valid,
    },
    STATUS: {
        'error': lambda m: _v(m.velocity_error), 'thrust': lambda m: m.thrust,
        'tilt': lambda m: m.tilt, 'saturation': lambda m: m.saturation,
        'armed': lambda m: m.armed, 'mode': lambda m: m.mode,
    },
    SETPOINT: {
        'yaw': lambda m: m.yaw, 'yaw_mode': lambda m: m.yaw_mode,
        'velocity': lambda m: _v(m.velocity), 'frame': lambda m: m.frame,
    },
    FSM: {'state': lambda m: m.state, 'name': lambda m: m.name},
    REFERENCE: {
        'q': lambda m: _q_ned_frd(m.pose.pose.orientation),
        'v_frd': lambda m: tuple(flu_to_frd(_v(m.twist.twist.linear)).tolist()),
    },
}


@dataclasses.dataclass
class Flight:
    """The columns of each topic found, ``t`` in seconds since ``t0`` (header stamps)."""

    bag: Path
    t0: float                                        # [s since the Unix epoch]
    topics: dict[str, dict[str, np.ndarray]]
    counts: dict[str, int]                           # messages per topic in the bag(s)

    def has(self, topic: str) -> bool:
        """Whether the topic was found with at least one message."""
        return topic in self.topics


def _read(bag: Path, wanted: set[str], progress: Callable[[float], None] | None
          ) -> tuple[dict[str, list[tuple[int, Any]]], dict[str, int]]:
    rows: dict[str, list[tuple[int, Any]]] = {}
    try:
        with AnyReader([bag]) as reader:
            counts = {c.topic: c.msgcount for c in reader.connections}
            conns = [c for c in reader.connections if c.topic in wanted]
            total = max(1, sum(c.msgcount for c in conns))
            for n, (conn, log_ns, raw) in enumerate(reader.messages(connections=conns)):
                msg = reader.deserialize(raw, conn.msgtype)
                header = getattr(msg, 'header', None)
                stamp = (header.stamp.sec * _NS + header.stamp.nanosec if header is not None
                         else log_ns)
                rows.setdefault(conn.topic, []).append((stamp, msg))
                if progress is not None and n % 2000 == 0:
                    progress(n / total)
    except (AnyReaderError, ReaderError, SerdeError, OSError) as exc:
        raise PlotError(f'{bag}: cannot read the bag: {" ".join(str(exc).split())}') from None
    return rows, counts


def load_flight(bag: str | Path, truth_bag: str | Path | None = None,
                progress: Callable[[float], None] | None = None) -> Flight:
    """Read the topics the figures use (whichever exist) from ``bag`` and ``truth_bag``."""
    bag = Path(bag)
    if not (bag / 'metadata.yaml').is_file():
        raise PlotError(f'{bag}: not a rosbag2 bag directory (no metadata.yaml)')
    wanted = set(COLUMNS) - ({TRUTH} if truth_bag is not None else set())
    rows, counts = _read(bag, wanted, progress)
    if truth_bag is not None:
        truth_bag = Path(truth_bag)
        if not (truth_bag / 'metadata.yaml').is_file():
            raise PlotError(f'{truth_bag}: not a rosbag2 bag directory (no metadata.yaml)')
        truth_rows, _ = _read(truth_bag, {TRUTH} if REFERENCE in rows else {TRUTH, REFERENCE},
                              None)
        rows.update(truth_rows)
    if not rows:
        raise PlotError(f'{bag} has none of the topics vaa plot reads: '
                        f'{", ".join(sorted(COLUMNS))}')
    t0 = min(r[0][0] for r in rows.values() if r) / _NS
    topics: dict[str, dict[str, np.ndarray]] = {}
    for topic, items in rows.items():
        items.sort(key=lambda item: item[0])
        cols = {'t': np.array([s for s, _ in items]) / _NS - t0}
        for name, get in COLUMNS[topic].items():
            cols[name] = np.array([get(m) for _, m in items])
        if 'q' in cols:
            cols['q'] = quat_normalize(cols['q'])
        if topic == REFERENCE:             # body ground velocity, turned by its own attitude
            cols['v_ned'] = np.einsum('nij,nj->ni', quat_to_matrix(cols['q']), cols['v_frd'])
        topics[topic] = cols
    return Flight(bag, t0, topics, counts)


# ------------------------------------------------------------------ figure helpers
def _axes(fig: Figure, rows: int, cols: int = 1) -> list[Any]:
    axes = fig.subplots(rows, cols, sharex=True, squeeze=False)
    return [ax for row in axes for ax in row]


def _rms(err: np.ndarray) -> float:
    err = err[np.isfinite(err)]
    return float(np.sqrt(np.mean(err ** 2))) if err.size else math.nan


def _on(t_from: np.ndarray, t_to: np.ndarray, values: np.ndarray) -> np.ndarray:
    """``values`` sampled at ``t_from`` linearly interpolated at ``t_to`` (per column)."""
    values = np.asarray(values, float)
    if values.ndim == 1:
        return np.interp(t_to, t_from, values, left=np.nan, right=np.nan)
    return np.column_stack([np.interp(t_to, t_from, values[:, k], left=np.nan, right=np.nan)
                            for k in range(values.shape[1])])


def fsm_bands(flight: Flight) -> list[tuple[float, float, str]]:
    """``(start, end, name)`` [s] of each FSM state flown, from /gs/fsm/state."""
    if not flight.has(FSM):
        return []
    fsm = flight.topics[FSM]
    t, names = fsm['t'], [str(n) for n in fsm['name']]
    end = max(float(np.max(cols['t'])) for cols in flight.topics.values())
    bands: list[tuple[float, float, str]] = []
    for k, name in enumerate(names):
        if bands and bands[-1][2] == name:
            continue
        if bands:
            bands[-1] = (bands[-1][0], float(t[k]), bands[-1][2])
        bands.append((float(t[k]), end, name))
    return bands


_BAND_COLOURS = ('#4c72b0', '#55a868', '#c44e52', '#8172b2', '#ccb974', '#64b5cd', '#937860')


def _finish(fig: Figure, flight: Flight, axes: list[Any], title: str) -> Figure:
    """FSM bands on every time axis, a figure legend for them, the title and x label."""
    bands = fsm_bands(flight)
    colours: dict[str, str] = {}
    for start, end, name in bands:
        colours.setdefault(name, _BAND_COLOURS[len(colours) % len(_BAND_COLOURS)])
        for ax in axes:
            ax.axvspan(start, end, color=colours[name], alpha=0.08, lw=0, label='_band')
    if colours:
        from matplotlib.patches import Patch

        fig.legend(handles=[Patch(color=c, alpha=0.3, label=f'FSM: {n}')
                            for n, c in colours.items()], loc='lower center',
                   ncol=min(len(colours), 6), fontsize='small', frameon=False)
    axes[-1].set_xlabel(f'time [s] since {_utc(flight.t0)}')
    for ax in axes:
        ax.grid(True, alpha=0.3)
        if ax.get_legend_handles_labels()[0]:
            ax.legend(loc='upper right', fontsize='small')
    fig.suptitle(title, fontsize='medium')
    fig.tight_layout(rect=(0, 0.04 if colours else 0, 1, 1))
    return fig


def _flag_rows(ax: Any, t: np.ndarray, flags: dict[str, np.ndarray], ylabel: str) -> None:
    """Boolean series as steps, one row each (low 0, high 1), named on the y axis."""
    for k, (name, values) in enumerate(flags.items()):
        ax.step(t, np.asarray(values, float) * 0.8 + 1.2 * k, where='post', lw=1, label=name)
    ax.set_yticks([1.2 * k + 0.4 for k in range(len(flags))], list(flags), fontsize='small')
    ax.set_ylabel(ylabel)


def _utc(t: float) -> str:
    import datetime

    return datetime.datetime.fromtimestamp(t, datetime.UTC).strftime('%Y-%m-%d %H:%M:%S UTC')


# ------------------------------------------------------------------ the figures
def fig6_drag(flight: Flight, fit: DragFit) -> Figure:
    """Paper Fig. 6: the drag regression, and measured vs drag-computed body velocity."""
    fig = _figure(figsize=(10, 7))
    gs = fig.add_gridspec(2, 2)
    scatter = [fig.add_subplot(gs[0, 0]), fig.add_subplot(gs[0, 1])]
    series = [fig.add_subplot(gs[1, :])]
    lo, hi = fit.ci95
    for k, (ax, axis) in enumerate(zip(scatter, 'xy', strict=True)):
        v, ratio = fit.v_body[:, k], fit.ratio[:, k]
        grid = np.linspace(float(np.min(v)), float(np.max(v)), 50)
        b = fit.intercept[k]
        ax.plot(v, ratio, '.', ms=2, alpha=0.5, label='0.1 s means')
        ax.plot(grid, fit.c * grid + b, 'k-', label=f'c = {fit.c:.5f} s/m')
        ax.fill_between(grid, lo * grid + b, hi * grid + b, color='k', alpha=0.15,
                        label=f'95 % [{lo:.5f}, {hi:.5f}]')
        ax.set_xlabel(f'mocap body velocity V_{axis} [m/s]')
        ax.set_ylabel(f'a_{axis} / a_z [-]')
        ax.grid(True, alpha=0.3)
        ax.legend(loc='upper right', fontsize='small')
    ax = series[0]
    for k, axis in enumerate('xy'):
        computed = (fit.ratio[:, k] - fit.intercept[k]) / fit.c
        ax.plot(fit.t - flight.t0, fit.v_body[:, k], '-', lw=1, label=f'V_{axis} mocap')
        ax.plot(fit.t - flight.t0, computed, '--', lw=1,
                label=f'V_{axis} from drag (RMS diff '
                      f'{_rms(computed - fit.v_body[:, k]):.3f} m/s)')
    ax.set_ylabel('body velocity [m/s]')
    _finish(fig, flight, series, f'Fig. 6: rotor drag, c = {fit.c:.5f} s/m '
            f'(95 % [{lo:.5f}, {hi:.5f}]), R^2 = {fit.r2:.3f}, {fit.samples} samples')
    return fig


def fig7_attitude(flight: Flight) -> Figure:
    """Paper Fig. 7: roll, pitch, yaw of the estimate against mocap and truth [deg]."""
    est = flight.topics[EST]
    eul = np.degrees(quat_to_euler_zyx(est['q']))              # (yaw, pitch, roll)
    fig = _figure(figsize=(10, 8))
    axes = _axes(fig, 3)
    refs = [(name, flight.topics[topic]) for name, topic in (
        ('mocap', MOCAP), (REFERENCE_LABEL, REFERENCE), ('truth', TRUTH)) if flight.has(topic)]
    title = []
    for ax, k, name in zip(axes, (2, 1, 0), ('roll', 'pitch', 'yaw'), strict=True):
        ax.plot(est['t'], eul[:, k], '-', lw=1, label=f'{name} estimate')
        for ref_name, ref in refs:
            ref_eul = np.degrees(quat_to_euler_zyx(ref['q']))
            style = '.' if ref_name == 'mocap' else '--'
            ax.plot(ref['t'], ref_eul[:, k], style, ms=2, lw=1, label=f'{name} {ref_name}')
            err = _on(ref['t'], est['t'], ref_eul[:, k]) - eul[:, k]
            if k == 0:
                err = (err + 180.0) % 360.0 - 180.0
            if ref_name == refs[-1][0]:
                title.append(f'{name} {_rms(err):.3f}')
        ax.set_ylabel(f'{name} [deg]')
    against = refs[-1][0] if refs else ''
    _finish(fig, flight, axes, 'Fig. 7: attitude' + (
        f'; RMS error against {against} [deg]: ' + ', '.join(title) if title else ''))
    return fig


def fig8_velocity(flight: Flight) -> Figure:
    """Paper Fig. 8: the inertial velocity estimate against the mocap velocity [m/s].

    With ``/reference/odom``, the autopilot's ground velocity too (dashed); the
    RMS in the title is against the mocap when there is one, else the reference.
    """
    est = flight.topics[EST]
    meas = flight.topics.get(VELOCITY)
    ref = flight.topics.get(REFERENCE)
    fig = _figure(figsize=(10, 8))
    axes = _axes(fig, 3)
    title = []
    for k, (ax, axis) in enumerate(zip(axes, 'NED', strict=True)):
        ax.plot(est['t'], est['v_ned'][:, k], '-', lw=1, label=f'v_{axis} estimate (200 Hz)')
        if ref is not None:
            ax.plot(ref['t'], ref['v_ned'][:, k], '--', lw=1,
                    label=f'v_{axis} {REFERENCE_LABEL}')
        if meas is not None:
            valid = meas['valid'].astype(bool)
            ax.plot(meas['t'][valid], meas['v_ned'][valid, k], '.', ms=2,
                    label=f'v_{axis} mocap (40 Hz)')
            err = _on(est['t'], meas['t'][valid], est['v_ned'][:, k]) - meas['v_ned'][valid, k]
        else:
            err = _on(est['t'], ref['t'], est['v_ned'][:, k]) - ref['v_ned'][:, k]
        title.append(f'{axis} {_rms(err):.3f}')
        ax.set_ylabel(f'v_{axis} [m/s]')
    against = 'mocap' if meas is not None else REFERENCE_LABEL
    _finish(fig, flight, axes, f'Fig. 8: inertial velocity; RMS estimate - {against} [m/s]: '
            + ', '.join(title))
    return fig


def desired_velocity_ned(flight: Flight) -> tuple[np.ndarray, np.ndarray]:
    """(t, V_d in NED (N, 3)) from the controller status: ``v - R (V - V_d)``."""
    est, st = flight.topics[EST], flight.topics[STATUS]
    armed = st['armed'].astype(bool)
    t = st['t'][armed]
    v = _on(est['t'], t, est['v_ned'])
    q = quat_normalize(_on(est['t'], t, est['q']))
    return t, v - np.einsum('nij,nj->ni', quat_to_matrix(q), st['error'][armed])


def fig9_tracking(flight: Flight) -> Figure:
    """Paper Fig. 9: desired against estimated velocity and yaw."""
    est = flight.topics[EST]
    t_d, v_d = desired_velocity_ned(flight)
    fig = _figure(figsize=(10, 9))
    axes = _axes(fig, 4)
    title = []
    for k, (ax, axis) in enumerate(zip(axes[:3], 'NED', strict=True)):
        ax.plot(est['t'], est['v_ned'][:, k], '-', lw=1, label=f'v_{axis} estimate')
        ax.plot(t_d, v_d[:, k], '--', lw=1, label=f'v_{axis} desired')
        title.append(f'{axis} {_rms(_on(est["t"], t_d, est["v_ned"][:, k]) - v_d[:, k]):.3f}')
        ax.set_ylabel(f'v_{axis} [m/s]')
    yaw = np.degrees(quat_to_euler_zyx(est['q'])[:, 0])
    axes[3].plot(est['t'], yaw, '-', lw=1, label='yaw estimate')
    if flight.has(SETPOINT):
        sp = flight.topics[SETPOINT]
        use = sp['yaw_mode'] == 1                                  # YAW_ANGLE
        axes[3].plot(sp['t'][use], np.degrees(sp['yaw'][use]), '--', lw=1, label='yaw desired')
    axes[3].set_ylabel('yaw [deg]')
    _finish(fig, flight, axes, 'Fig. 9: velocity tracking; RMS estimate - desired [m/s]: '
            + ', '.join(title))
    return fig


def fig_wind(flight: Flight) -> Figure:
    """Wind estimate against truth, horizontal [m/s], with where it is observable."""
    est = flight.topics[EST]
    fig = _figure(figsize=(10, 6))
    axes = _axes(fig, 3)
    truth = flight.topics.get(TRUTH)
    title = ''
    for k, (ax, axis) in enumerate(zip(axes[:2], 'NE', strict=True)):
        ax.plot(est['t'], est['wind'][:, k], '-', lw=1, label=f'W_{axis} estimate')
        if truth is not None:
            ax.plot(truth['t'], truth['wind'][:, k], '--', lw=1, label=f'W_{axis} truth')
        ax.set_ylabel(f'W_{axis} [m/s]')
    if truth is not None:
        err = _on(truth['t'], est['t'], truth['wind'][:, :2]) - est['wind'][:, :2]
        obs = est['wind_observable'].astype(bool)
        title = (f'; horizontal RMS error over the bag '
                 f'{_rms(np.linalg.norm(err, axis=1)):.3f} m/s, '
                 f'{_rms(np.linalg.norm(err[obs], axis=1)):.3f} while observable')
    axes[2].step(est['t'], est['wind_observable'].astype(float), where='post', lw=1,
                 label='wind observable')
    axes[2].set_ylabel('flag [0/1]')
    _finish(fig, flight, axes, 'Wind' + title)
    return fig


def fig_biases(flight: Flight) -> Figure:
    """Gyroscope and accelerometer bias estimates (Filter 1) against truth, FRD."""
    est = flight.topics[EST]
    truth = flight.topics.get(TRUTH)
    fig = _figure(figsize=(10, 7))
    axes = _axes(fig, 2)
    title = []
    for ax, key, unit, scale in ((axes[0], 'gyro_bias', 'deg/s', 180.0 / math.pi),
                                 (axes[1], 'accel_bias', 'm/s^2', 1.0)):
        for k, axis in enumerate('xyz'):
            line = ax.plot(est['t'], est[key][:, k] * scale, '-', lw=1,
                           label=f'{axis} estimate')[0]
            if truth is not None:
                ax.plot(truth['t'], truth[key][:, k] * scale, '--', lw=1,
                        color=line.get_color(), label=f'{axis} truth')
        if truth is not None:
            err = (_on(truth['t'], est['t'], truth[key]) - est[key]) * scale
            title.append(f'{key.replace("_", " ")} {_rms(np.linalg.norm(err, axis=1)):.4f} '
                         f'{unit}')
        ax.set_ylabel(f'{key.replace("_", " ")} [{unit}]')
    _finish(fig, flight, axes, 'Biases (FRD)' + ('; RMS error: ' + ', '.join(title)
                                                 if title else ''))
    return fig


def fig_health(flight: Flight) -> Figure:
    """Innovations, filter disagreement and the status and observability flags."""
    est = flight.topics[EST]
    fig = _figure(figsize=(10, 9))
    axes = _axes(fig, 4)
    axes[0].plot(est['t'], est['innov_body'], lw=1, label='|~V1| body (drag model)')
    axes[0].plot(est['t'], est['innov_world'], lw=1, label='|~v2| world (mocap)')
    axes[0].set_ylabel('innovation [m/s]')
    axes[1].plot(est['t'], np.degrees(est['innov_mag']), lw=1, label='yaw innovation')
    axes[1].set_ylabel('yaw innovation [deg]')
    axes[2].plot(est['t'], np.degrees(est['disagreement']), lw=1, label='angle of R1 R2^T')
    axes[2].set_ylabel('filter disagreement [deg]')
    flags = ('initialized', 'aiding', 'accel_bias_observable', 'drag_known', 'wind_observable')
    _flag_rows(axes[3], est['t'], {name.replace('_', ' '): est[name] for name in flags},
               'flags (low 0, high 1)')
    status = axes[3].twinx()
    status.step(est['t'], est['status'], 'k:', where='post', lw=1)
    status.set_ylabel('status (0-4, dotted)')
    status.set_ylim(-0.5, 6.5)
    world = est['innov_world'][np.isfinite(est['innov_world'])]
    median = float(np.median(world)) if world.size else math.nan
    _finish(fig, flight, axes, f'Estimator health; median |~v2| {median:.3f} m/s, max '
            f'disagreement {np.degrees(np.nanmax(est["disagreement"])):.2f} deg')
    return fig


def fig_drag_coefficient(flight: Flight) -> Figure:
    """The drag coefficient c the estimator uses, its online standard deviation, truth."""
    est = flight.topics[EST]
    fig = _figure(figsize=(10, 5))
    axes = _axes(fig, 2)
    axes[0].plot(est['t'], est['c'], lw=1, label='c estimate')
    std = est['c_std']
    axes[0].fill_between(est['t'], est['c'] - 1.96 * std, est['c'] + 1.96 * std, alpha=0.2,
                         label='95 % (online fit)')
    title = f'Drag coefficient: final {est["c"][-1]:.5f} s/m'
    if flight.has(TRUTH):
        truth = flight.topics[TRUTH]
        axes[0].plot(truth['t'], truth['c'], '--', lw=1, label='c truth')
        title += f' (truth {truth["c"][-1]:.5f})'
    axes[0].set_ylabel('c [s/m]')
    axes[1].step(est['t'], est['drag_known'].astype(float), where='post', lw=1,
                 label='c known (trusted)')
    axes[1].set_ylabel('flag [0/1]')
    _finish(fig, flight, axes, title)
    return fig


def fig_saturation(flight: Flight) -> Figure:
    """The controller's commanded thrust and tilt, and its saturation flags."""
    st = flight.topics[STATUS]
    fig = _figure(figsize=(10, 7))
    axes = _axes(fig, 3)
    axes[0].plot(st['t'], st['thrust'], lw=1, label='thrust T_d')
    axes[0].set_ylabel('thrust [N]')
    axes[1].plot(st['t'], np.degrees(st['tilt']), lw=1, label='tilt of q_d')
    axes[1].set_ylabel('tilt [deg]')
    sat = st['saturation'].astype(int)
    _flag_rows(axes[2], st['t'], {f'{name} saturated': (sat >> k) & 1 for k, name in
                                  enumerate(('thrust', 'tilt', 'motor', 'yaw'))},
               'saturated (low 0, high 1)')
    armed = st['armed'].astype(bool)
    share = float(np.mean(sat[armed] != 0)) if armed.any() else 0.0
    _finish(fig, flight, axes, f'Controller: saturated {100 * share:.1f} % of the armed time')
    return fig


def fig_imu(flight: Flight) -> Figure:
    """The raw gyroscope and accelerometer samples (FRD)."""
    imu = flight.topics[IMU]
    fig = _figure(figsize=(10, 6))
    axes = _axes(fig, 2)
    for k, axis in enumerate('xyz'):
        axes[0].plot(imu['t'], np.degrees(imu['gyro'][:, k]), lw=0.6, label=f'omega_{axis}')
        axes[1].plot(imu['t'], imu['accel'][:, k], lw=0.6, label=f'a_{axis}')
    axes[0].set_ylabel('gyro [deg/s]')
    axes[1].set_ylabel('specific force [m/s^2]')
    rate = (len(imu['t']) - 1) / max(float(imu['t'][-1] - imu['t'][0]), 1e-9)
    _finish(fig, flight, axes, f'IMU (FRD), {len(imu["t"])} samples at {rate:.1f} Hz')
    return fig


@dataclasses.dataclass(frozen=True)
class FigureSpec:
    """One figure: its file name, the topics it needs, and how to draw it."""

    name: str
    needs: tuple[str, ...]
    draw: Callable[[Flight], Figure]
    needs_one_of: tuple[str, ...] = ()      # at least one of these too, if given


def _drag_figure(flight: Flight) -> Figure:
    return fig6_drag(flight, calibrate_drag(flight.bag))


def _figure(**kwargs: Any) -> Figure:
    """A new matplotlib Figure (imported here: ``vaa --help`` must not wait for matplotlib)."""
    from matplotlib.figure import Figure

    return Figure(**kwargs)


FIGURES: tuple[FigureSpec, ...] = (
    FigureSpec('fig6_drag', (IMU, MOCAP), _drag_figure),
    FigureSpec('fig7_attitude', (EST,), fig7_attitude),
    FigureSpec('fig8_velocity', (EST,), fig8_velocity, (VELOCITY, REFERENCE)),
    FigureSpec('fig9_tracking', (EST, STATUS), fig9_tracking),
    FigureSpec('wind', (EST,), fig_wind),
    FigureSpec('biases', (EST,), fig_biases),
    FigureSpec('health', (EST,), fig_health),
    FigureSpec('drag_coefficient', (EST,), fig_drag_coefficient),
    FigureSpec('saturation', (STATUS,), fig_saturation),
    FigureSpec('imu', (IMU,), fig_imu),
)


def draw_all(flight: Flight, only: set[str] | None = None
             ) -> tuple[dict[str, Figure], dict[str, str]]:
    """The figures the bag allows (name -> Figure) and why each other one is skipped."""
    figures: dict[str, Figure] = {}
    skipped: dict[str, str] = {}
    for spec in FIGURES:
        if only is not None and spec.name not in only:
            continue
        missing = [topic for topic in spec.needs if not flight.has(topic)]
        if spec.needs_one_of and not any(flight.has(topic) for topic in spec.needs_one_of):
            missing.append(' or '.join(spec.needs_one_of))
        if missing:
            skipped[spec.name] = f'no {" or ".join(missing)} in {flight.bag}'
            continue
        try:
            figures[spec.name] = spec.draw(flight)
        except CalibrationError as exc:
            skipped[spec.name] = str(exc)
    return figures, skipped


def save(figures: dict[str, Figure], out_dir: Path, dpi: int = 100) -> list[Path]:
    """Write each figure as ``out_dir/NAME.png``; return the paths."""
    out_dir.mkdir(parents=True, exist_ok=True)
    paths = []
    for name, fig in figures.items():
        path = out_dir / f'{name}.png'
        fig.savefig(path, dpi=dpi)
        paths.append(path)
    return paths
