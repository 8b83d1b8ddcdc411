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
import importlib
import time
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np
import yaml
from rclpy.serialization import deserialize_message

from vaa_common.bag import BagError, BagWriter, iter_messages
from vaa_common.frames import FrameError, enu_to_ned, q_enu_flu_to_q_ned_frd
from vaa_common.qos import CONTROL, bag_profile
from vaa_estimator import ros_state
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


def _message_class(type_name: str):
    pkg, _, name = type_name.partition('/msg/')
    return getattr(importlib.import_module(f'{pkg}.msg'), name)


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
    classes = {topic: _message_class(EXPECTED[kind]) for topic, kind in wanted.items()}

    events: list[tuple[float, int, str, Any]] = []
    try:
        for i, (topic, _type, data, _log, _pub) in enumerate(iter_messages(in_bag)):
            kind = wanted.get(topic)
            if kind is None:
                continue
            msg = deserialize_message(data, classes[topic])
            events.append((ros_state.seconds(msg.header.stamp), i, kind, msg))
    except BagError as exc:
        raise ReplayError(str(exc)) from None
    events.sort(key=lambda e: (e[0], e[1]))
    if not any(kind == 'imu' for _, _, kind, _ in events):
        raise ReplayError(f'{in_bag}: no IMU messages on {topics["imu"]}')

    core = AvEstimator(params)
    mocap = MocapVelocity(mocap_params)
    state_enc, vel_enc = ros_state.EstimatorEncoder(), ros_state.VelocityEncoder()
    counts = dict.fromkeys(OUTPUTS, 0)
    first_t = events[0][0]
    span = max(events[-1][0] - first_t, 1e-9)
    initialized_at = None
    wall0 = time.perf_counter()
    core_time = 0.0
    with BagWriter(out_bag) as bag:
        for topic, type_name in OUTPUTS.items():
            bag.add_topic(topic, type_name, bag_profile(CONTROL))
        for n, (t, _, kind, msg) in enumerate(events):
            ns = int(round(t * 1e9))
            if kind == 'imu':
                _, gyro, accel = ros_state.imu_sample(msg)
                if perturb is not None:
                    perturb(t, core)
                c0 = time.perf_counter()
                out = core.imu(t, gyro, accel)
                core_time += time.perf_counter() - c0
                if out.initialized and initialized_at is None:
                    initialized_at = t - first_t
                bag.write('/uav/estimator/state', state_enc.state(out), ns)
                bag.write('/uav/estimator/odom', state_enc.odom(out), ns)
                counts['/uav/estimator/state'] += 1
                counts['/uav/estimator/odom'] += 1
            elif kind == 'mag':
                core.mag(*ros_state.mag_sample(msg))
            elif kind == 'esc':
                core.esc(*ros_state.esc_sample(msg))
            else:
                p, o = msg.pose.position, msg.pose.orientation
                try:
                    q = q_enu_flu_to_q_ned_frd((o.w, o.x, o.y, o.z))
                except FrameError:
                    q = np.full(4, np.nan)          # the core rejects and counts it
                res = mocap.update(t, enu_to_ned((p.x, p.y, p.z)), q)
                if res.accepted:
                    bag.write('/uav/velocity/measured', vel_enc.mocap(res), ns)
                    counts['/uav/velocity/measured'] += 1
                    core.velocity(VelocityInput(
                        t=t - res.delay,
                        velocity_ned=tuple(res.velocity_ned) if res.valid else None,
                        q_ned_frd=tuple(res.q_ned_frd), position_ned=tuple(res.position_ned),
                        t_pose=t))
            if progress is not None and n % 2000 == 0:
                progress((t - first_t) / span)
    if progress is not None:
        progress(1.0)
    steps = max(counts['/uav/estimator/state'], 1)
    return ReplayResult(counts, time.perf_counter() - wall0, span, initialized_at,
                        core.rejected_imu, core.rejected_velocity, core_time / steps * 1e6)
