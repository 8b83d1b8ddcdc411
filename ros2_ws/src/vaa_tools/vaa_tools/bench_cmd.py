"""``vaa bench``: speed benchmarks that print numbers (never pass/fail).

vaa bench sim    batch simulator speed as a multiple of real time
"""

from __future__ import annotations

import argparse
import statistics
import tempfile
from pathlib import Path


def add_parser(sub: argparse._SubParsersAction) -> None:
    """Register ``vaa bench`` and its targets."""
    p = sub.add_parser('bench', help='benchmarks (print numbers)',
                       description='Benchmarks of the project; each prints its measurements.')
    targets = p.add_subparsers(dest='target', metavar='TARGET')
    targets.required = True
    s = targets.add_parser(
        'sim', help='batch simulator speed (target: >= 20x real time on one core)',
        description='Run a scenario in the batch simulator (1 kHz physics, 200 Hz IMU and truth, '
                    'all sensors, radio link, stand-in autopilot) and print simulated seconds per '
                    'wall-clock second, with and without writing the bag.',
        formatter_class=argparse.ArgumentDefaultsHelpFormatter)
    s.add_argument('--scenario', default='figure8')
    s.add_argument('--duration', type=float, default=60.0, help='seconds simulated per run')
    s.add_argument('--repeat', type=int, default=3, help='runs per configuration')
    s.add_argument('--seed', type=int, default=1)
    s.set_defaults(func=bench_sim)


def bench_sim(args: argparse.Namespace) -> int:
    """Print batch simulation speed."""
    from vaa_sim import ros_batch, scenario

    sc = scenario.load(args.scenario)
    print(f'vaa bench sim: scenario {sc.name}, {args.duration:.0f} s per run, '
          f'{args.repeat} runs, physics {sc.sim.physics_rate:.0f} Hz, '
          f'IMU {sc.sim.imu.rate:.0f} Hz')
    for label, with_bag in (('with bag', True), ('no bag', False)):
        factors = []
        for i in range(args.repeat):
            with tempfile.TemporaryDirectory() as tmp:
                out = Path(tmp) / 'bag' if with_bag else None
                result = ros_batch.run_batch(sc, args.duration, args.seed + i, out)
            factors.append(result.real_time_factor)
        print(f'  {label:8s}: median {statistics.median(factors):5.1f}x real time '
              f'(best {max(factors):.1f}x, worst {min(factors):.1f}x)')
    return 0
