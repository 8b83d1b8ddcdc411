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
        description='Read a rosbag2 bag (MCAP; metadata v8 or v9; from ros2 bag, this project, '
                    'the rosbags library or vaa import of a PX4/ArduPilot log, any vehicle) with '
                    'sensor_msgs/Imu (FLU, specific force), sensor_msgs/MagneticField (FLU, '
                    'tesla), the velocity aiding (motion capture: geometry_msgs/PoseStamped, map '
                    'ENU; or GNSS: geometry_msgs/TwistStamped or TwistWithCovarianceStamped, map '
                    'ENU, with sensor_msgs/NavSatFix for the declination) and optionally '
                    'vaa_msgs/EscStatus; run the mc_quat_pos_control (or GNSS) and av_estimator '
                    'cores on the header stamps, deterministically and as fast as possible; '
                    'write a new bag with /uav/velocity/measured, /uav/estimator/state and '
                    '/uav/estimator/odom (metadata v9, ros2msg schemas). With GNSS aiding the '
                    'receiver latency is taken from the log (vaa import stores EKF2_GPS_DELAY / '
                    'GPS_DELAY_MS) or --gps-delay, and the magnetic declination from the log or '
                    'the World Magnetic Model at the first fix, unless --params sets '
                    'mag_declination. Exit 1 with a one-line error for a missing topic, a wrong '
                    'type, a corrupt bag or bad parameters.',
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
    p.add_argument('--gps-topic', default='/uav/gps/velocity', help='GNSS velocity (map ENU)')
    p.add_argument('--gps-fix-topic', default='/uav/gps/fix', help='GNSS fix (NavSatFix), '
                   'optional: local position and declination')
    p.add_argument('--aiding', choices=['auto', 'mocap', 'gps', 'none'], default='auto',
                   help='velocity aiding: auto = mocap if the bag has its topic, else gps, '
                        'else none (attitude from IMU, magnetometer and drag model only)')
    p.add_argument('--gps-delay', type=float, default=None, metavar='S',
                   help='GNSS receiver latency [s, 0-2] (default: the log\'s, else 0.11)')
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    """Execute ``vaa replay``; returns the exit code."""
    from vaa_estimator.ros_replay import ReplayError, replay

    bar = Progress(f'vaa replay {args.in_bag.name}', 1.0)
    topics = {'imu': args.imu_topic, 'mag': args.mag_topic, 'mocap': args.mocap_topic,
              'esc': args.esc_topic, 'gps': args.gps_topic, 'gps_fix': args.gps_fix_topic}
    try:
        result = replay(args.in_bag, args.output, topics, args.params, progress=bar.update,
                        aiding=args.aiding, gps_delay=args.gps_delay)
    except ReplayError as exc:
        bar.close()
        print(f'vaa replay: error: {exc}', file=sys.stderr)
        return 1
    bar.close()
    for note in result.notes:
        print(note)
    init = ('never' if result.initialized_at is None
            else f'{result.initialized_at:.2f} s after the first IMU sample')
    print(f'replayed {result.duration:.1f} s of data in {result.wall_time:.2f} s ('
          + ', '.join(f'{k} {v:.2f} s' for k, v in result.split.items())
          + f'); estimator initialised {init}')
    for topic, count in result.counts.items():
        print(f'  {topic:24s} {count:7d}')
    gps = ''.join(f', GNSS {reason}: {n}' for reason, n in sorted(result.rejected_gps.items()))
    print(f'rejected: {result.rejected_imu} IMU samples, {result.rejected_velocity} velocity '
          f'measurements{gps}; bag: {args.output}')
    return 0
