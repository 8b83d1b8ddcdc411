"""Test node for vaa_common.ros_node.run_node: a minimal node run exactly as the real ones.

Usage: run_node_probe.py [--hang-in-teardown S] [--bad-parameter] [--ros-args ...]
Prints ``spinning, N objects frozen`` once its timer has fired, so a test knows
when to send SIGINT (N: ``gc.get_freeze_count()``). ``--hang-in-teardown S``
makes destroy_node block for S seconds (as the Fast DDS participant teardown
can) with the watchdog set to 1 s;
``--bad-parameter`` raises a ParameterException while the node is built.
"""

from __future__ import annotations

import argparse
import gc
import sys
import time

from rclpy.exceptions import ParameterException
from rclpy.node import Node

from vaa_common import ros_node


class Probe(Node):
    """Says ``spinning`` from its first timer callback."""

    def __init__(self, hang: float, bad: bool) -> None:
        super().__init__('run_node_probe')
        if bad:
            raise ParameterException('rate must be positive', ['rate'])
        self.hang = hang
        self.said = False
        self.create_timer(0.05, self.tick)

    def tick(self) -> None:
        if not self.said:
            print(f'spinning, {gc.get_freeze_count()} objects frozen', flush=True)
            self.said = True

    def destroy_node(self) -> None:
        time.sleep(self.hang)
        super().destroy_node()


def main() -> None:
    argv = sys.argv[1:]
    ros_args = argv[argv.index('--ros-args'):] if '--ros-args' in argv else []
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument('--hang-in-teardown', type=float, default=0.0, metavar='S')
    parser.add_argument('--bad-parameter', action='store_true')
    args = parser.parse_args(argv[:len(argv) - len(ros_args)])
    if args.hang_in_teardown:
        ros_node.TEARDOWN_TIMEOUT = 1.0
    ros_node.run_node(lambda: Probe(args.hang_in_teardown, args.bad_parameter),
                      'run_node_probe', ['run_node_probe', *ros_args])


if __name__ == '__main__':
    main()
