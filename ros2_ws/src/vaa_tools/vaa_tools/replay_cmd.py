"""``vaa replay``: run mc_quat_pos_control and av_estimator offline on a bag."""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from vaa_tools.progress import Progress


def add_parser(sub: argparse._SubParsersAction) -> None:
    """Register ``vaa replay``."""
    p = sub.add_parser(
        'replay', help='run the estimator offline on a bag',
        description='Read a rosbag2 bag (MCAP; metadata v8 or v9; from ros2 bag, this project or '
                    'the rosbags library, any vehicle) with sensor_msgs/Imu (FLU, specific '
                    'force), sensor_msgs/MagneticField (FLU, tesla), geometry_msgs/PoseStamped '
                    '(map ENU) and optionally vaa_msgs/EscStatus; run the mc_quat_pos_control '
                    'and av_estimator cores on the header stamps, deterministically and as fast '
                    'as possible; write a new bag with /uav/velocity/measured, '
                    '/uav/estimator/state and /uav/estimator/odom (metadata v9, ros2msg '
                    'schemas). Exit 1 with a one-line error for a missing topic, a wrong type, '
                    'a corrupt bag or bad parameters.',
        formatter_class=argparse.ArgumentDefaultsHelpFormatter)
    p.add_argument('in_bag', type=Path, metavar='IN_BAG', help='input bag directory')
    p.add_argument('-o', '--output', type=Path, required=True, metavar='OUT_BAG',
                   help='output bag directory to create (must not exist)')
    p.add_argument('--params', type=Path, default=None, metavar='FILE',
                   help='ROS parameter YAML (sections av_estimator, mc_quat_pos_control or /**)')
    p.add_argument('--imu-topic', default='/uav/imu')
    p.add_argument('--mag-topic', default='/uav/mag')
    p.add_argument('--mocap-topic', default='/uav/mocap/pose')
    p.add_argument('--esc-topic', default='/uav/esc', help='optional (magnetometer current '
                   'compensation, ground detection)')
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    """Execute ``vaa replay``; returns the exit code."""
    from vaa_estimator.ros_replay import ReplayError, replay

    bar = Progress(f'vaa replay {args.in_bag.name}', 1.0)
    topics = {'imu': args.imu_topic, 'mag': args.mag_topic, 'mocap': args.mocap_topic,
              'esc': args.esc_topic}
    try:
        result = replay(args.in_bag, args.output, topics, args.params, progress=bar.update)
    except ReplayError as exc:
        bar.close()
        print(f'vaa replay: error: {exc}', file=sys.stderr)
        return 1
    bar.close()
    init = ('never' if result.initialized_at is None
            else f'{result.initialized_at:.2f} s after the first IMU sample')
    print(f'replayed {result.duration:.1f} s of data in {result.wall_time:.2f} s ('
          + ', '.join(f'{k} {v:.2f} s' for k, v in result.split.items())
          + f'); estimator initialised {init}')
    for topic, count in result.counts.items():
        print(f'  {topic:24s} {count:7d}')
    print(f'rejected: {result.rejected_imu} IMU samples, {result.rejected_velocity} velocity '
          f'measurements; bag: {args.output}')
    return 0
