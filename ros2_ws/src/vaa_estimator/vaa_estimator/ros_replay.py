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
from vaa_estimator import conversions as ros_state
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

    ``perturb(t, core)``, if given, is called before every IMU step (tests use it to
    start the filters from a bad attitude mid-flight).
    """
    in_bag, out_bag = Path(in_bag), Path(out_bag)
    if not in_bag.is_dir():
        raise ReplayError(f'{in_bag}: no such bag directory')
    if out_bag.exists():
        raise ReplayError(f'{out_bag} already exists; choose a new output bag')
    params, mocap_params = load_params(params_file)
    wanted = _wanted(in_bag, topics)
    wall0 = time.perf_counter()
    events = _read_events(in_bag, wanted)
    if not any(kind == 'imu' for _, _, kind, _ in events):
        raise ReplayError(f'{in_bag}: no IMU messages on {topics["imu"]}')
    read_time = time.perf_counter() - wall0

    core = AvEstimator(params)
    mocap = MocapVelocity(mocap_params)
    state_enc, vel_enc = ros_state.EstimatorEncoder(), ros_state.VelocityEncoder()
    counts = dict.fromkeys(OUTPUTS, 0)
    first_t = events[0][0]
    span = max(events[-1][0] - first_t, 1e-9)
    initialized_at = None
    core_time = filter_time = mocap_time = 0.0
    perf = time.perf_counter
    with BagWriter(out_bag) as bag:
        for topic, type_name in OUTPUTS.items():
            bag.add_topic(topic, type_name, bag_profile(CONTROL))
        for n, (t, ns, kind, sample) in enumerate(events):
            if kind == 'imu':
                _, gyro, accel = sample
                if perturb is not None:
                    perturb(t, core)
                c0 = perf()
                out = core.imu(t, gyro, accel)
                c1 = perf()
                core_time += c1 - c0
                if out.initialized and initialized_at is None:
                    initialized_at = t - first_t
                bag.write('/uav/estimator/state', state_enc.state(out), ns)
                bag.write('/uav/estimator/odom', state_enc.odom(out), ns)
                counts['/uav/estimator/state'] += 1
                counts['/uav/estimator/odom'] += 1
            elif kind == 'mag':
                c0 = perf()
                core.mag(*sample)
                filter_time += perf() - c0
            elif kind == 'esc':
                c0 = perf()
                core.esc(*sample)
                filter_time += perf() - c0
            else:
                position_ned, q = sample
                c0 = perf()
                res = mocap.update(t, position_ned, q)
                mocap_time += perf() - c0
                if res.accepted:
                    bag.write('/uav/velocity/measured', vel_enc.mocap(res), ns)
                    counts['/uav/velocity/measured'] += 1
                    c0 = perf()
                    core.velocity(_velocity_input(t, res))
                    filter_time += perf() - c0
            if progress is not None and n % 2000 == 0:
                progress((t - first_t) / span)
    if progress is not None:
        progress(1.0)
    steps = max(counts['/uav/estimator/state'], 1)
    wall = time.perf_counter() - wall0
    filters = core_time + filter_time
    split = {'read': read_time, 'filters': filters, 'mocap velocity': mocap_time,
             'write': wall - read_time - filters - mocap_time}
    return ReplayResult(counts, wall, span, initialized_at, core.rejected_imu,
                        core.rejected_velocity, core_time / steps * 1e6, split)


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
    them (vaa_common.ros_raw, ros_state.EscDecoder: no rclpy message
    objects); a pose becomes ``(position NED, q_ned_frd)``, NaN when its
    quaternion is not a rotation (the mocap core rejects and counts it).
    Equal stamps keep the bag's order.
    """
    imu, mag, esc = ImuDecoder(), MagDecoder(), ros_state.EscDecoder()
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
