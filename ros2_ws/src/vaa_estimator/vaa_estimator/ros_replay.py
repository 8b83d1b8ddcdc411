"""``vaa replay``: mc_quat_pos_control and av_estimator offline on a recorded bag.

Reads a rosbag2 bag (MCAP, metadata v8 or v9: from ``ros2 bag``, this
project or the ``rosbags`` library) with sensor_msgs/Imu (FLU, specific
force), sensor_msgs/MagneticField (FLU, T), geometry_msgs/PoseStamped (map
ENU) and optionally vaa_msgs/EscStatus, runs the same cores as the nodes on
the messages' header stamps (sorted by stamp: deterministic, and free of the
recording's delivery jitter), and writes a bag with /uav/velocity/measured,
/uav/estimator/state and /uav/estimator/odom, stamped and logged at the
input stamps. Nothing here depends on the vehicle that was recorded.
"""

from __future__ import annotations

import dataclasses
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
from vaa_estimator.mocap_velocity import MocapVelocity, MocapVelocityParams
from vaa_estimator.params import EstimatorParameterError, EstimatorParams

EXPECTED = {
    'imu': 'sensor_msgs/msg/Imu',
    'mag': 'sensor_msgs/msg/MagneticField',
    'mocap': 'geometry_msgs/msg/PoseStamped',
    'esc': 'vaa_msgs/msg/EscStatus',
}
REQUIRED = ('imu', 'mag', 'mocap')
OUTPUTS = {
    '/uav/velocity/measured': 'vaa_msgs/msg/VelocityMeasurement',
    '/uav/estimator/state': 'vaa_msgs/msg/EstimatorState',
    '/uav/estimator/odom': 'nav_msgs/msg/Odometry',
}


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
    (MocapVelocity.update), ``write`` (encoding and writing the output bag)."""


def load_params(path: str | Path | None) -> tuple[EstimatorParams, MocapVelocityParams]:
    """Read a ROS parameter file (``av_estimator:`` / ``mc_quat_pos_control:`` / ``/**:``)."""
    est: dict[str, Any] = {}
    moc: dict[str, Any] = {}
    if path is not None:
        try:
            data = yaml.safe_load(Path(path).read_text(encoding='utf-8')) or {}
        except (OSError, yaml.YAMLError) as exc:
            raise ReplayError(f'cannot read parameters {path}: {exc}') from None
        for node, section in data.items():
            values = (section or {}).get('ros__parameters', {})
            if node in ('av_estimator', '/**'):
                est.update(values)
            if node in ('mc_quat_pos_control', '/**'):
                moc.update(values)
    names = {f.name for f in dataclasses.fields(EstimatorParams)}
    unknown = sorted(set(est) - names)
    if unknown:
        raise ReplayError(f'unknown av_estimator parameter(s): {", ".join(unknown)}')
    for key, value in list(est.items()):
        if isinstance(value, list):
            est[key] = tuple(float(v) for v in value)
    try:
        params = EstimatorParams(**est).validate()
        moc_names = {f.name for f in dataclasses.fields(MocapVelocityParams)}
        mocap = MocapVelocityParams(**{k: v for k, v in moc.items() if k in moc_names})
    except (EstimatorParameterError, ValueError, TypeError) as exc:
        raise ReplayError(f'bad parameter: {exc}') from None
    return params, mocap


def _topic_types(bag: Path) -> dict[str, str]:
    try:
        meta = yaml.safe_load((bag / 'metadata.yaml').read_text(encoding='utf-8'))
        info = meta['rosbag2_bagfile_information']
        return {t['topic_metadata']['name']: t['topic_metadata']['type']
                for t in info['topics_with_message_count']}
    except FileNotFoundError:
        raise ReplayError(f'{bag} is not a rosbag2 bag (no metadata.yaml)') from None
    except (OSError, yaml.YAMLError, KeyError, TypeError) as exc:
        raise ReplayError(f'{bag}/metadata.yaml is not valid: {exc}') from None


def replay(in_bag: str | Path, out_bag: str | Path, topics: dict[str, str],
           params_file: str | Path | None = None,
           progress: Callable[[float], None] | None = None,
           perturb: Callable[[float, AvEstimator], None] | None = None) -> ReplayResult:
    """Replay ``in_bag`` into a new bag ``out_bag``; ``topics`` maps imu/mag/mocap/esc to names.

    The steps: check the bags (:func:`_check_bags`), read the parameters and the
    wanted topics, read and sort the input messages (:func:`_read_events`), run
    every message through its core into the output bag (:class:`_ReplayLoop`),
    and sum up where the time went.

    ``perturb(t, core)``, if given, is called before every IMU step (tests use it to
    start the filters from a bad attitude mid-flight).
    """
    in_bag, out_bag = _check_bags(in_bag, out_bag)
    params, mocap_params = load_params(params_file)
    wanted = _wanted(in_bag, topics)
    wall0 = time.perf_counter()
    events = _read_events(in_bag, wanted)
    if not any(kind == 'imu' for _, _, kind, _ in events):
        raise ReplayError(f'{in_bag}: no IMU messages on {topics["imu"]}')
    read_time = time.perf_counter() - wall0

    loop = _ReplayLoop(AvEstimator(params), MocapVelocity(mocap_params), perturb)
    with BagWriter(out_bag) as bag:
        for topic, type_name in OUTPUTS.items():
            bag.add_topic(topic, type_name, bag_profile(CONTROL))
        loop.run(events, bag, progress)
    if progress is not None:
        progress(1.0)
    wall = time.perf_counter() - wall0
    return loop.result(wall, read_time)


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
                 perturb: Callable[[float, AvEstimator], None] | None):
        """Start with empty counts and timers."""
        self.core = core
        self.mocap = mocap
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

    def result(self, wall: float, read_time: float) -> ReplayResult:
        """What the replay did, with the split of the wall time ``wall`` [s]."""
        steps = max(self.counts['/uav/estimator/state'], 1)
        filters = self.core_time + self.filter_time
        split = {'read': read_time, 'filters': filters, 'mocap velocity': self.mocap_time,
                 'write': wall - read_time - filters - self.mocap_time}
        return ReplayResult(self.counts, wall, self.span, self.initialized_at,
                            self.core.rejected_imu, self.core.rejected_velocity,
                            self.core_time / steps * 1e6, split)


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
    events = _read_events(in_bag, _wanted(in_bag, topics))
    mocap = MocapVelocity(mocap_params)
    inputs: list[tuple[str, Any]] = []
    for t, _ns, kind, sample in events:
        if kind != 'mocap':
            inputs.append((kind, sample))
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


def _wanted(in_bag: Path, topics: dict[str, str]) -> dict[str, str]:
    """Topic -> kind of the inputs present, after checking the required ones and the types."""
    types = _topic_types(in_bag)
    wanted: dict[str, str] = {}
    for kind, topic in topics.items():
        if topic not in types:
            if kind in REQUIRED:
                raise ReplayError(f'topic {topic} ({kind}) is not in {in_bag}; '
                                  f'it has: {", ".join(sorted(types))}')
            continue
        if types[topic] != EXPECTED[kind]:
            raise ReplayError(f'topic {topic} has type {types[topic]}, expected {EXPECTED[kind]}')
        wanted[topic] = kind
    return wanted


def _read_events(in_bag: Path, wanted: dict[str, str]) -> list[tuple[float, int, str, Any]]:
    """The wanted messages as ``(t, stamp_ns, kind, sample)``, sorted by header stamp.

    The sensors are decoded from their bytes as the live estimator decodes
    them (vaa_common.ros_raw, conversions.EscDecoder: no rclpy message
    objects); a pose becomes ``(position NED, q_ned_frd)``, NaN when its
    quaternion is not a rotation (the mocap core rejects and counts it).
    Equal stamps keep the bag's order.
    """
    imu, mag, esc = ImuDecoder(), MagDecoder(), conversions.EscDecoder()
    pose = CdrUnpacker(EXPECTED['mocap'])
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
            else:
                v = pose.unpack(data)
                ns = v[sec] * 1_000_000_000 + v[nsec]
                try:
                    q = q_enu_flu_to_q_ned_frd(tuple(v[i] for i in wxyz))
                except FrameError:
                    q = np.full(4, np.nan)
                sample = (enu_to_ned(tuple(v[i] for i in xyz)), q)
            events.append((ns * 1e-9, ns, i, kind, sample))
    except BagError as exc:
        raise ReplayError(str(exc)) from None
    events.sort(key=lambda e: (e[1], e[2]))
    return [(t, ns, kind, sample) for t, ns, _, kind, sample in events]
