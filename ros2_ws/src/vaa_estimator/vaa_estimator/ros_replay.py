"""``vaa replay``: mc_quat_pos_control and av_estimator offline on a recorded bag.

Reads a rosbag2 bag (MCAP, metadata v8 or v9: from ``ros2 bag``, this
project, the ``rosbags`` library or ``vaa import`` of a PX4 / ArduPilot log)
with sensor_msgs/Imu (FLU, specific force), sensor_msgs/MagneticField (FLU,
T) and the velocity aiding: motion capture (geometry_msgs/PoseStamped, map
ENU) or GNSS (geometry_msgs/TwistStamped or TwistWithCovarianceStamped, map
ENU, with sensor_msgs/NavSatFix), optionally vaa_msgs/EscStatus. It runs the
same cores as the nodes on the messages' header stamps (sorted by stamp:
deterministic, and free of the recording's delivery jitter), and writes a
bag with /uav/velocity/measured, /uav/estimator/state and
/uav/estimator/odom, stamped and logged at the input stamps.

Aiding (``aiding``): ``mocap`` (the pose through mc_quat_pos_control's core),
``gps`` (the GNSS velocity through :mod:`vaa_estimator.gps_velocity`, with
the receiver latency and the GPS parameter profile ``GPS_PROFILE``, the
declination from the World Magnetic Model at the first fix), ``none``
(attitude from the IMU, magnetometer and drag model only) or ``auto``: mocap
when the bag has it, else GPS, else none. Nothing here depends on the vehicle
that was recorded.
"""

from __future__ import annotations

import dataclasses
import math
import time
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np
import yaml

from vaa_bag import BagError, BagWriter, iter_messages
from vaa_bag.ros_qos import bag_profile
from vaa_common.frames import FrameError, enu_to_ned, flu_to_frd, q_enu_flu_to_q_ned_frd
from vaa_common.qos import CONTROL
from vaa_common.ros_cdr import CdrUnpacker, indices
from vaa_common.ros_raw import ImuDecoder, MagDecoder
from vaa_estimator import conversions
from vaa_estimator.av_estimator import AvEstimator, VelocityInput
from vaa_estimator.declination import (
    DeclinationError,
    declination_rad,
    field_ned_tesla,
    flight_year,
)
from vaa_estimator.gps_velocity import GpsFix, GpsVelocity, GpsVelocityParams
from vaa_estimator.mocap_velocity import MocapVelocity, MocapVelocityParams
from vaa_estimator.params import GPS_PROFILE, EstimatorParameterError, EstimatorParams

#: kind -> the message types accepted for it.
EXPECTED: dict[str, tuple[str, ...]] = {
    'imu': ('sensor_msgs/msg/Imu',),
    'mag': ('sensor_msgs/msg/MagneticField',),
    'mocap': ('geometry_msgs/msg/PoseStamped',),
    'esc': ('vaa_msgs/msg/EscStatus',),
    'gps': ('geometry_msgs/msg/TwistWithCovarianceStamped', 'geometry_msgs/msg/TwistStamped'),
    'gps_fix': ('sensor_msgs/msg/NavSatFix',),
}
#: The default topic of each input kind (``vaa import`` writes these).
DEFAULT_TOPICS: dict[str, str] = {
    'imu': '/uav/imu', 'mag': '/uav/mag', 'mocap': '/uav/mocap/pose', 'esc': '/uav/esc',
    'gps': '/uav/gps/velocity', 'gps_fix': '/uav/gps/fix',
}
AIDING_MODES = ('auto', 'mocap', 'gps', 'none')
OUTPUTS = {
    '/uav/velocity/measured': 'vaa_msgs/msg/VelocityMeasurement',
    '/uav/estimator/state': 'vaa_msgs/msg/EstimatorState',
    '/uav/estimator/odom': 'nav_msgs/msg/Odometry',
}
#: metadata.yaml custom_data keys written by ``vaa import`` that the replay uses.
CUSTOM_GPS_DELAY = 'vaa.import.gps_delay_s'
CUSTOM_DECLINATION = 'vaa.import.mag_declination_rad'
CUSTOM_UTC_START = 'vaa.import.utc_start_s'
#: The simulator's truth topic: a bag of vaa sim (its GNSS stamps are measurement times).
SIM_TRUTH = '/sim/truth'


class ReplayError(Exception):
    """The input cannot be replayed (missing topic, wrong type, corrupt bag, bad params)."""


@dataclasses.dataclass
class ReplayResult:
    """What a replay did."""

    counts: dict[str, int]
    wall_time: float                # [s]
    duration: float                 # [s] of data
    initialized_at: float | None    # [s] after the first IMU stamp
    rejected_imu: int
    rejected_velocity: int
    core_us_per_step: float         # [us] mean time of AvEstimator.imu (the filters alone)
    split: dict[str, float] = dataclasses.field(default_factory=dict)
    """[s] where the wall time went: ``read`` (bag reading and decoding, sorting),
    ``filters`` (AvEstimator.imu, .mag, .esc, .velocity), ``mocap velocity``
    (MocapVelocity.update or GpsVelocity.update), ``write`` (encoding and writing)."""
    aiding: str = 'mocap'           # the aiding used: mocap, gps or none
    notes: list[str] = dataclasses.field(default_factory=list)
    """What the replay chose for the user (aiding, declination, GPS delay), one line each."""
    rejected_gps: dict[str, int] = dataclasses.field(default_factory=dict)
    """GNSS samples refused, by reason (``gps`` aiding)."""


def _param_sections(path: str | Path | None) -> tuple[dict[str, Any], dict[str, Any]]:
    """The (av_estimator, mc_quat_pos_control) values of a ROS parameter file."""
    est: dict[str, Any] = {}
    moc: dict[str, Any] = {}
    if path is None:
        return est, moc
    try:
        data = yaml.safe_load(Path(path).read_text(encoding='utf-8')) or {}
    except (OSError, yaml.YAMLError) as exc:
        raise ReplayError(f'cannot read parameters {path}: {exc}') from None
    if not isinstance(data, dict):
        raise ReplayError(f'{path}: not a ROS parameter file (no node sections)')
    for node, section in data.items():
        values = (section or {}).get('ros__parameters', {}) if isinstance(section, dict) else {}
        if node in ('av_estimator', '/**'):
            est.update(values)
        if node in ('mc_quat_pos_control', '/**'):
            moc.update(values)
    return est, moc


def _estimator_params(values: dict[str, Any]) -> EstimatorParams:
    names = {f.name for f in dataclasses.fields(EstimatorParams)}
    unknown = sorted(set(values) - names)
    if unknown:
        raise ReplayError(f'unknown av_estimator parameter(s): {", ".join(unknown)}')
    values = {k: (tuple(float(x) for x in v) if isinstance(v, list) else v)
              for k, v in values.items()}
    try:
        return EstimatorParams(**values).validate()
    except (EstimatorParameterError, ValueError, TypeError) as exc:
        raise ReplayError(f'bad parameter: {exc}') from None


def _mocap_params(values: dict[str, Any]) -> MocapVelocityParams:
    names = {f.name for f in dataclasses.fields(MocapVelocityParams)}
    try:
        return MocapVelocityParams(**{k: v for k, v in values.items() if k in names})
    except (ValueError, TypeError) as exc:
        raise ReplayError(f'bad parameter: {exc}') from None


def load_params(path: str | Path | None) -> tuple[EstimatorParams, MocapVelocityParams]:
    """Read a ROS parameter file (``av_estimator:`` / ``mc_quat_pos_control:`` / ``/**:``)."""
    est, moc = _param_sections(path)
    return _estimator_params(est), _mocap_params(moc)


def _bag_metadata(bag: Path) -> tuple[dict[str, str], dict[str, str]]:
    """(topic -> type, custom_data) of a bag's metadata.yaml."""
    try:
        meta = yaml.safe_load((bag / 'metadata.yaml').read_text(encoding='utf-8'))
        info = meta['rosbag2_bagfile_information']
        types = {t['topic_metadata']['name']: t['topic_metadata']['type']
                 for t in info['topics_with_message_count']
                 if t.get('message_count', 1)}      # a topic without messages is not there
        custom = {str(k): str(v) for k, v in (info.get('custom_data') or {}).items()}
        return types, custom
    except FileNotFoundError:
        raise ReplayError(f'{bag} is not a rosbag2 bag (no metadata.yaml)') from None
    except (OSError, yaml.YAMLError, KeyError, TypeError, AttributeError) as exc:
        raise ReplayError(f'{bag}/metadata.yaml is not valid: {exc}') from None


def _topic_types(bag: Path) -> dict[str, str]:
    return _bag_metadata(bag)[0]


def choose_aiding(aiding: str, types: dict[str, str], topics: dict[str, str]) -> str:
    """The aiding to use: ``auto`` is mocap if its topic is there, else gps, else none."""
    if aiding not in AIDING_MODES:
        raise ReplayError(f'aiding {aiding!r} is not one of {", ".join(AIDING_MODES)}')
    if aiding != 'auto':
        return aiding
    if topics.get('mocap') in types:
        return 'mocap'
    if topics.get('gps') in types:
        return 'gps'
    return 'none'


def replay(in_bag: str | Path, out_bag: str | Path, topics: dict[str, str],
           params_file: str | Path | None = None,
           progress: Callable[[float], None] | None = None,
           perturb: Callable[[float, AvEstimator], None] | None = None,
           aiding: str = 'auto', gps_delay: float | None = None) -> ReplayResult:
    """Replay ``in_bag`` into a new bag ``out_bag``; ``topics`` maps input kinds to names.

    The kinds are those of ``DEFAULT_TOPICS`` (missing ones take their default).
    The steps: check the bags (:func:`_check_bags`), choose the aiding
    (:func:`choose_aiding`), read the parameters (for ``gps``: ``GPS_PROFILE``
    under the file's values, the declination from the bag or the World
    Magnetic Model unless the file sets it), read and sort the input messages
    (:func:`_read_events`), run every message through its core into the output
    bag (:class:`_ReplayLoop`), and sum up where the time went.

    ``gps_delay`` [s] overrides the receiver latency (default: the log's
    EKF2_GPS_DELAY / GPS_DELAY_MS as ``vaa import`` stored it; 0 for a ``vaa sim`` bag,
    whose receiver stamps the instant it measured; else 0.11 s, PX4's default).
    ``perturb(t, core)``, if given, is called before every IMU step (tests use it to
    start the filters from a bad attitude mid-flight).
    """
    in_bag, out_bag = _check_bags(in_bag, out_bag)
    topics = {**DEFAULT_TOPICS, **topics}
    types, custom = _bag_metadata(in_bag)
    mode = choose_aiding(aiding, types, topics)
    wanted = _wanted(types, in_bag, topics, mode)
    est_values, moc_values = _param_sections(params_file)
    mocap_params = _mocap_params(moc_values)
    _estimator_params(est_values)          # the file's own values checked before reading
    notes = [f'aiding: {mode}' + {'mocap': ' (motion capture pose)',
                                  'gps': ' (GNSS velocity)',
                                  'none': ' (none: attitude from IMU, magnetometer and drag '
                                          'model only)'}[mode]]
    if 'mag' not in wanted.values():
        notes.append('no magnetometer: the heading comes from the GNSS velocity while '
                     'accelerating only')
    wall0 = time.perf_counter()
    events = _read_events(in_bag, wanted, types)
    if not any(kind == 'imu' for _, _, kind, _ in events):
        raise ReplayError(f'{in_bag}: no IMU messages on {topics["imu"]}')
    read_time = time.perf_counter() - wall0

    gps_core = None
    values = dict(est_values)
    if mode == 'gps':
        values = {**GPS_PROFILE, **est_values}
        delay = gps_delay
        if delay is None and CUSTOM_GPS_DELAY in custom:
            delay = _float(custom[CUSTOM_GPS_DELAY])
        if delay is None and SIM_TRUTH in types:
            delay = 0.0              # vaa sim stamps its receiver's samples at their instant
        delay = GpsVelocityParams().delay_s if delay is None else delay
        try:
            gps_core = GpsVelocity(GpsVelocityParams(delay_s=delay))
        except ValueError as exc:
            raise ReplayError(f'bad GPS delay: {exc}') from None
        notes.append(f'GPS latency: {delay * 1000:.0f} ms')
        if 'mag_declination' not in est_values and 'mag_field_ned' not in est_values:
            decl, field, source = _declination(custom, events)
            if decl is not None:
                values['mag_declination'] = decl
            if field is not None:
                values['mag_field_ned'] = field
            notes.append(f'declination: {source}')
    params = _estimator_params(values)
    loop = _ReplayLoop(AvEstimator(params), MocapVelocity(mocap_params), perturb, gps_core)
    with BagWriter(out_bag) as bag:
        for topic, type_name in OUTPUTS.items():
            bag.add_topic(topic, type_name, bag_profile(CONTROL))
        loop.run(events, bag, progress)
    if progress is not None:
        progress(1.0)
    wall = time.perf_counter() - wall0
    result = loop.result(wall, read_time)
    result.aiding = mode
    result.notes = notes
    return result


def _float(text: str) -> float | None:
    try:
        value = float(text)
    except ValueError:
        return None
    return value if math.isfinite(value) else None


def _declination(custom: dict[str, str], events: list[tuple[float, int, str, Any]]
                 ) -> tuple[float | None, tuple[float, float, float] | None, str]:
    """(declination [rad], earth field [T, NED], their origin), None where unknown.

    The log's declination parameter when it has one; else the World Magnetic Model
    at the first fix on the flight's date, with its whole field (the estimator then
    refers the heading to it and refuses magnetometer samples whose dip or strength
    is not the earth's).
    """
    if CUSTOM_DECLINATION in custom and _float(custom[CUSTOM_DECLINATION]) is not None:
        value = float(custom[CUSTOM_DECLINATION])
        return value, None, f'{math.degrees(value):.2f} deg (the log\'s parameter)'
    fix = next((s for _, _, kind, s in events if kind == 'gps_fix' and s.valid), None)
    if fix is None:
        configured = math.degrees(EstimatorParams().mag_declination)
        return None, None, f'no GPS fix: the configured {configured:.2f} deg'
    dated = _float(custom.get(CUSTOM_UTC_START, '')) is not None
    year = flight_year(custom.get(CUSTOM_UTC_START))
    try:
        value = declination_rad(fix.lat_deg, fix.lon_deg, fix.alt_m, year)
        field = field_ned_tesla(fix.lat_deg, fix.lon_deg, fix.alt_m, year)
    except DeclinationError as exc:
        return None, None, f'not computed ({exc})'
    when = f'{year:.1f}' if dated else f'{year:.1f} (the log has no date)'
    dip = math.degrees(math.atan2(field[2], math.hypot(field[0], field[1])))
    return value, field, (f'{math.degrees(value):.2f} deg, dip {dip:.1f} deg, '
                          f'{math.sqrt(sum(c * c for c in field)) * 1e6:.1f} uT (World '
                          f'Magnetic Model at {fix.lat_deg:.4f}, {fix.lon_deg:.4f}, {when})')


def _check_bags(in_bag: str | Path, out_bag: str | Path) -> tuple[Path, Path]:
    """(input, output) as paths: the input a directory, the output not there yet."""
    in_bag, out_bag = Path(in_bag), Path(out_bag)
    if not in_bag.is_dir():
        raise ReplayError(f'{in_bag}: no such bag directory')
    if out_bag.exists():
        raise ReplayError(f'{out_bag} already exists; choose a new output bag')
    return in_bag, out_bag


class _ReplayLoop:
    """The replay's per-message steps: each input through its core, the outputs into the bag.

    IMU samples go through :meth:`AvEstimator.imu` (timed alone: the core's time per
    step) and become an EstimatorState and an Odometry; magnetometer and ESC
    samples are stored in the core; a pose goes through mc_quat_pos_control's
    core (:class:`MocapVelocity`) and, when accepted, becomes a
    VelocityMeasurement and the core's velocity input. Everything is stamped and
    logged at the input's header stamp.
    """

    def __init__(self, core: AvEstimator, mocap: MocapVelocity,
                 perturb: Callable[[float, AvEstimator], None] | None,
                 gps: GpsVelocity | None = None):
        """Start with empty counts and timers."""
        self.core = core
        self.mocap = mocap
        self.gps = gps
        self.gps_rejected: dict[str, int] = {}
        self.perturb = perturb
        self.state_enc = conversions.EstimatorEncoder()
        self.vel_enc = conversions.VelocityEncoder()
        self.counts = dict.fromkeys(OUTPUTS, 0)
        self.first_t = 0.0
        self.span = 1e-9                 # [s] of data
        self.initialized_at: float | None = None
        self.core_time = 0.0             # [s] in AvEstimator.imu
        self.filter_time = 0.0           # [s] in AvEstimator.mag, .esc, .velocity
        self.mocap_time = 0.0            # [s] in MocapVelocity.update

    def run(self, events: list[tuple[float, int, str, Any]], bag: BagWriter,
            progress: Callable[[float], None] | None) -> None:
        """Every event (``(t, stamp_ns, kind, sample)``, sorted; at least one) into ``bag``."""
        self.first_t = first_t = events[0][0]
        self.span = span = max(events[-1][0] - first_t, 1e-9)
        for n, (t, ns, kind, sample) in enumerate(events):
            if kind == 'imu':
                self._imu(t, ns, sample, bag)
            elif kind == 'mag':
                self._sensor(self.core.mag, sample)
            elif kind == 'esc':
                self._sensor(self.core.esc, sample)
            elif kind == 'gps':
                self._gps(t, ns, sample, bag)
            elif kind == 'gps_fix':
                if self.gps is not None:
                    self.gps.add_fix(sample)
            else:
                self._pose(t, ns, sample, bag)
            if progress is not None and n % 2000 == 0:
                progress((t - first_t) / span)

    def _imu(self, t: float, ns: int, sample: Any, bag: BagWriter) -> None:
        """One estimator step; its EstimatorState and Odometry into the bag."""
        _, gyro, accel = sample
        core = self.core
        if self.perturb is not None:
            self.perturb(t, core)
        c0 = time.perf_counter()
        out = core.imu(t, gyro, accel)
        c1 = time.perf_counter()
        self.core_time += c1 - c0
        if out.initialized and self.initialized_at is None:
            self.initialized_at = t - self.first_t
        enc, counts = self.state_enc, self.counts
        bag.write('/uav/estimator/state', enc.state(out), ns)
        bag.write('/uav/estimator/odom', enc.odom(out), ns)
        counts['/uav/estimator/state'] += 1
        counts['/uav/estimator/odom'] += 1

    def _sensor(self, store: Callable[..., bool], sample: Any) -> None:
        """A magnetometer or ESC sample into the core (``AvEstimator.mag`` or ``.esc``)."""
        c0 = time.perf_counter()
        store(*sample)
        self.filter_time += time.perf_counter() - c0

    def _pose(self, t: float, ns: int, sample: Any, bag: BagWriter) -> None:
        """A mocap pose: velocity by mc_quat_pos_control's core; if accepted, out and in."""
        position_ned, q = sample
        c0 = time.perf_counter()
        res = self.mocap.update(t, position_ned, q)
        self.mocap_time += time.perf_counter() - c0
        if res.accepted:
            bag.write('/uav/velocity/measured', self.vel_enc.mocap(res), ns)
            self.counts['/uav/velocity/measured'] += 1
            c0 = time.perf_counter()
            self.core.velocity(_velocity_input(t, res))
            self.filter_time += time.perf_counter() - c0

    def _gps(self, t: float, ns: int, sample: Any, bag: BagWriter) -> None:
        """A GNSS velocity: checked and dated by GpsVelocity; if accepted, out and in."""
        if self.gps is None:
            return
        v_ned, accuracy = sample
        c0 = time.perf_counter()
        res = self.gps.update(t, v_ned, accuracy)
        self.mocap_time += time.perf_counter() - c0
        if not res.accepted:
            self.gps_rejected[res.kind] = self.gps_rejected.get(res.kind, 0) + 1
            return
        bag.write('/uav/velocity/measured',
                  self.vel_enc.gps(res.measurement, accuracy, self.gps.rejected), ns)
        self.counts['/uav/velocity/measured'] += 1
        c0 = time.perf_counter()
        self.core.velocity(res.measurement)
        self.filter_time += time.perf_counter() - c0

    def result(self, wall: float, read_time: float) -> ReplayResult:
        """What the replay did, with the split of the wall time ``wall`` [s]."""
        steps = max(self.counts['/uav/estimator/state'], 1)
        filters = self.core_time + self.filter_time
        split = {'read': read_time, 'filters': filters, 'mocap velocity': self.mocap_time,
                 'write': wall - read_time - filters - self.mocap_time}
        return ReplayResult(self.counts, wall, self.span, self.initialized_at,
                            self.core.rejected_imu, self.core.rejected_velocity,
                            self.core_time / steps * 1e6, split,
                            rejected_gps=dict(self.gps_rejected))


def time_core(in_bag: str | Path, topics: dict[str, str],
              params_file: str | Path | None = None) -> float:
    """Mean time of one ``AvEstimator.imu`` call [us] over a bag, timed as the baselines are.

    The inputs are decoded and the mocap velocities computed first; then the
    core runs over them with ``time.perf_counter`` around each IMU step only
    and nothing else in the loop (as ``vaa_tools.baseline`` times the ahrs
    filters). Inside a replay the same step takes about 10 % longer: the bag
    writing between the steps evicts the core's data from the CPU caches.
    """
    in_bag = Path(in_bag)
    if not in_bag.is_dir():
        raise ReplayError(f'{in_bag}: no such bag directory')
    params, mocap_params = load_params(params_file)
    topics = {**DEFAULT_TOPICS, **topics}
    types = _topic_types(in_bag)
    events = _read_events(in_bag, _wanted(types, in_bag, topics, 'mocap'), types)
    mocap = MocapVelocity(mocap_params)
    inputs: list[tuple[str, Any]] = []
    for t, _ns, kind, sample in events:
        if kind not in ('mocap', 'gps', 'gps_fix'):
            inputs.append((kind, sample))
            continue
        if kind != 'mocap':
            continue
        res = mocap.update(t, *sample)
        if res.accepted:
            inputs.append(('velocity', _velocity_input(t, res)))
    core = AvEstimator(params)
    perf = time.perf_counter
    spent, steps = 0.0, 0
    for kind, sample in inputs:
        if kind == 'imu':
            c0 = perf()
            core.imu(*sample)
            spent += perf() - c0
            steps += 1
        elif kind == 'mag':
            core.mag(*sample)
        elif kind == 'esc':
            core.esc(*sample)
        else:
            core.velocity(sample)
    if not steps:
        raise ReplayError(f'{in_bag}: no IMU messages on {topics["imu"]}')
    return spent / steps * 1e6


def _velocity_input(t: float, res: Any) -> VelocityInput:
    """The core's input from an accepted MocapVelocity result of the pose stamped t."""
    return VelocityInput(t=t - res.delay,
                         velocity_ned=tuple(res.velocity_ned) if res.valid else None,
                         q_ned_frd=tuple(res.q_ned_frd), position_ned=tuple(res.position_ned),
                         t_pose=t)


#: The inputs each aiding needs; the rest are optional.
REQUIRED: dict[str, tuple[str, ...]] = {
    'mocap': ('imu', 'mag', 'mocap'), 'gps': ('imu', 'gps'), 'none': ('imu', 'mag')}
#: The inputs each aiding reads.
USED: dict[str, tuple[str, ...]] = {
    'mocap': ('imu', 'mag', 'mocap', 'esc'), 'gps': ('imu', 'mag', 'gps', 'gps_fix', 'esc'),
    'none': ('imu', 'mag', 'esc')}


def _wanted(types: dict[str, str], in_bag: Path, topics: dict[str, str],
            mode: str) -> dict[str, str]:
    """Topic -> kind of the inputs ``mode`` uses, after checking the required ones and types."""
    wanted: dict[str, str] = {}
    for kind in USED[mode]:
        topic = topics[kind]
        if topic not in types:
            if kind in REQUIRED[mode]:
                raise ReplayError(f'topic {topic} ({kind}) is not in {in_bag}; '
                                  f'it has: {", ".join(sorted(types))}')
            continue
        if types[topic] not in EXPECTED[kind]:
            raise ReplayError(f'topic {topic} has type {types[topic]}, expected '
                              f'{" or ".join(EXPECTED[kind])}')
        wanted[topic] = kind
    return wanted


class _GpsDecoder:
    """GNSS velocity (TwistStamped or TwistWithCovarianceStamped, map ENU) and fix messages."""

    def __init__(self, velocity_type: str | None):
        self.vel = CdrUnpacker(velocity_type) if velocity_type else None
        if self.vel is not None:
            base = 'twist.twist' if 'Covariance' in (velocity_type or '') else 'twist'
            self.vel_stamp = indices(self.vel, 'header.stamp.sec', 'header.stamp.nanosec')
            self.vel_xyz = indices(self.vel, *(f'{base}.linear.{a}' for a in 'xyz'))
            self.vel_var = (indices(self.vel, 'twist.covariance[0]', 'twist.covariance[7]')
                            if base == 'twist.twist' else None)
        self.fix = CdrUnpacker('sensor_msgs/msg/NavSatFix')
        self.fix_idx = indices(self.fix, 'header.stamp.sec', 'header.stamp.nanosec',
                               'status.status', 'latitude', 'longitude', 'altitude')

    def velocity(self, data: bytes) -> tuple[int, tuple[tuple[float, float, float], float]]:
        """(stamp ns, (v NED [m/s], horizontal speed accuracy [m/s], 0 = unknown))."""
        assert self.vel is not None
        v = self.vel.unpack(data)
        ns = v[self.vel_stamp[0]] * 1_000_000_000 + v[self.vel_stamp[1]]
        accuracy = 0.0
        if self.vel_var is not None:
            var = max(v[self.vel_var[0]], v[self.vel_var[1]])
            accuracy = math.sqrt(var) if var > 0.0 else 0.0
        v_ned = enu_to_ned(tuple(v[i] for i in self.vel_xyz))
        return ns, ((float(v_ned[0]), float(v_ned[1]), float(v_ned[2])), accuracy)

    def navsat(self, data: bytes) -> tuple[int, GpsFix]:
        """(stamp ns, the fix); ``valid`` when status >= STATUS_FIX (0)."""
        sec, nsec, status, lat, lon, alt = (self.fix.unpack(data)[i] for i in self.fix_idx)
        ns = sec * 1_000_000_000 + nsec
        return ns, GpsFix(ns * 1e-9, float(lat), float(lon), float(alt), status >= 0)


def _read_events(in_bag: Path, wanted: dict[str, str],
                 types: dict[str, str] | None = None) -> list[tuple[float, int, str, Any]]:
    """The wanted messages as ``(t, stamp_ns, kind, sample)``, sorted by header stamp.

    The sensors are decoded from their bytes as the live estimator decodes
    them (vaa_common.ros_raw, conversions.EscDecoder: no rclpy message
    objects); a pose becomes ``(position NED, q_ned_frd)``, NaN when its
    quaternion is not a rotation (the mocap core rejects and counts it).
    Equal stamps keep the bag's order.
    """
    imu, mag, esc = ImuDecoder(), MagDecoder(), conversions.EscDecoder()
    gps_topic = next((t for t, k in wanted.items() if k == 'gps'), None)
    gps = _GpsDecoder((types or {}).get(gps_topic) if gps_topic else None)
    pose = CdrUnpacker(EXPECTED['mocap'][0])
    sec, nsec = indices(pose, 'header.stamp.sec', 'header.stamp.nanosec')
    xyz = indices(pose, 'pose.position.x', 'pose.position.y', 'pose.position.z')
    wxyz = indices(pose, *(f'pose.orientation.{a}' for a in 'wxyz'))
    events: list[tuple[float, int, int, str, Any]] = []
    try:
        for i, (topic, _type, data, _log, _pub) in enumerate(
                iter_messages(in_bag, topics=list(wanted), in_order=False)):
            kind = wanted[topic]
            if kind == 'imu':
                s = imu(data)
                sample: Any = (s.t, tuple(flu_to_frd(s.gyro_flu).tolist()),
                               tuple(flu_to_frd(s.accel_flu).tolist()))
                ns = s.stamp_ns
            elif kind == 'mag':
                m = mag(data)
                sample, ns = (m.t, tuple(flu_to_frd(m.field_flu).tolist())), m.stamp_ns
            elif kind == 'esc':
                sample = esc(data)
                ns = int(round(sample[0] * 1e9))
            elif kind == 'gps':
                ns, sample = gps.velocity(data)
            elif kind == 'gps_fix':
                ns, sample = gps.navsat(data)
            else:
                v = pose.unpack(data)
                ns = v[sec] * 1_000_000_000 + v[nsec]
                try:
                    q = q_enu_flu_to_q_ned_frd(tuple(v[i] for i in wxyz))
                except FrameError:
                    q = np.full(4, np.nan)
                sample = (enu_to_ned(tuple(v[i] for i in xyz)), q)
            events.append((ns * 1e-9, ns, i, kind, sample))
    except (BagError, FrameError) as exc:
        raise ReplayError(str(exc)) from None
    events.sort(key=lambda e: (e[1], e[2]))
    return [(t, ns, kind, sample) for t, ns, _, kind, sample in events]
