"""The ``vaa`` command: the project's own jobs.

Subcommands so far:
    vaa doctor    check that the environment can run the stack (exit 1 if not)
    vaa sim       batch-simulate a scenario into a rosbag2 MCAP bag
    vaa replay    run the estimator offline on a bag
    vaa evaluate  estimator accuracy against the simulator's truth
    vaa compare   our estimator and the baselines against the autopilot, per flight phase
    vaa bench     benchmarks that print numbers (``vaa bench sim``)
    vaa bag       bag tools (``vaa bag repair DIR`` after a killed recorder)
    vaa calibrate drag coefficient and magnetometer calibration from a bag
    vaa import    a PX4 ULog or ArduPilot DataFlash log as a bag

A later issue adds ``plot``.
"""

from __future__ import annotations

import argparse
import sys
from collections.abc import Sequence

from vaa_ros2cli import bag as cli_bag
from vaa_tools import (
    bench_cmd,
    calibrate_cmd,
    compare_cmd,
    evaluate_cmd,
    import_cmd,
    plot_cmd,
    replay_cmd,
    report_cmd,
    ros_doctor,
    sim_cmd,
)


def build_parser() -> argparse.ArgumentParser:
    """Build the argument parser of ``vaa`` and its subcommands."""
    parser = argparse.ArgumentParser(
        prog='vaa', description='Tools of the velocity-aided attitude (VAA) quadrotor stack.')
    sub = parser.add_subparsers(dest='command', metavar='COMMAND')
    sub.required = True
    p_doctor = sub.add_parser(
        'doctor', help='check the Python, ROS 2 and message setup',
        description='Check that this shell can run the stack: Python version, rclpy and its '
                    'RMW, the vaa_msgs package, and a ROS context. Exit 1 if a check fails.')
    p_doctor.set_defaults(func=lambda args: ros_doctor.run(sys.stdout))
    sim_cmd.add_parser(sub)
    replay_cmd.add_parser(sub)
    evaluate_cmd.add_parser(sub)
    compare_cmd.add_parser(sub)
    bench_cmd.add_parser(sub)
    cli_bag.add_vaa_parser(sub)
    calibrate_cmd.add_parser(sub)
    plot_cmd.add_parser(sub)
    report_cmd.add_parser(sub)
    import_cmd.add_parser(sub)
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point; returns the process exit code."""
    args = build_parser().parse_args(argv)
    if args.command == 'bag':
        return cli_bag.run(args)
    return int(args.func(args))


if __name__ == '__main__':
    sys.exit(main())
