"""``vaa sim``: a batch simulation written to a rosbag2 MCAP bag.

Runs the simulator core closed loop with the flight stack in one process,
faster than real time, and records the same topics a live run would.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from vaa_tools.progress import Progress


def add_parser(sub: argparse._SubParsersAction) -> None:
    """Register ``vaa sim``."""
    p = sub.add_parser(
        'sim', help='batch-simulate a scenario into a bag',
        description='Fly a scenario in the batch simulator (1 kHz physics; sensors, Vicon, radio '
                    'link and faults as in the live graph) faster than real time, and write a '
                    'rosbag2 MCAP bag (metadata v9) with the topics of a live recording. '
                    '--stack paper flies on the project\'s av_estimator and velocity/attitude '
                    'controller cores (no ground truth); --stack truth on the truth-fed '
                    'stand-in autopilot (vaa_sim.flight_stack.TruthAutopilot).',
        formatter_class=argparse.ArgumentDefaultsHelpFormatter)
    p.add_argument('--scenario', default='figure8',
                   help='scenario name (see --list) or path to a scenario YAML file')
    p.add_argument('--duration', type=float, default=None,
                   help='seconds to simulate (default: the scenario\'s duration)')
    p.add_argument('--seed', type=int, default=0, help='random seed (same seed, same bag)')
    p.add_argument('-o', '--output', type=Path, help='bag directory to create (must not exist)')
    p.add_argument('--start-time', type=float, default=None,
                   help='Unix time [s] of simulation time 0 in the stamps (default 2026-01-01)')
    p.add_argument('--stack', choices=('truth', 'paper'), default='truth',
                   help='flight stack: truth-fed stand-in, or estimator + controller cores')
    p.add_argument('--set', action='append', default=[], metavar='KEY=VALUE', dest='overrides',
                   help='override a scenario value by its dotted name, the value in YAML '
                        '(repeatable), e.g. --set sim.vehicle.mass=1.95 '
                        '--set "sim.wind.mean_ned=[3, 0, 0]"')
    p.add_argument('--list', action='store_true', help='list the scenarios and exit')
    p.set_defaults(func=run)


def parse_overrides(items: list[str]) -> dict[str, object]:
    """``['sim.vehicle.mass=1.95']`` -> ``{'sim.vehicle.mass': 1.95}`` (values parsed as YAML)."""
    import yaml

    from vaa_sim.params import ParameterError

    out: dict[str, object] = {}
    for item in items:
        key, sep, text = item.partition('=')
        if not sep or not key.strip():
            raise ParameterError(f'--set {item!r}: expected KEY=VALUE')
        try:
            out[key.strip()] = yaml.safe_load(text)
        except yaml.YAMLError as exc:
            reason = ' '.join(str(getattr(exc, 'problem', None) or exc).split())
            raise ParameterError(f'--set {item!r}: the value is not YAML ({reason})') from None
    return out


def run(args: argparse.Namespace) -> int:
    """Execute ``vaa sim``; returns the exit code."""
    from vaa_sim import ros_batch, scenario
    from vaa_sim.params import ParameterError

    if args.list:
        for name in scenario.available():
            print(f'{name:16s} {scenario.load(name).description}')
        return 0
    if args.output is None:
        print('vaa sim: error: -o/--output BAG is required', file=sys.stderr)
        return 2
    if args.output.exists():
        print(f'vaa sim: error: {args.output} already exists; choose a new bag directory',
              file=sys.stderr)
        return 1
    try:
        sc = scenario.load(args.scenario, parse_overrides(args.overrides))
    except ParameterError as exc:
        print(f'vaa sim: error: {exc}', file=sys.stderr)
        return 1
    duration = sc.duration if args.duration is None else args.duration
    if not 0.0 < duration <= 3600.0:
        print('vaa sim: error: --duration must be in (0, 3600] s', file=sys.stderr)
        return 2
    start = ros_batch.DEFAULT_START_TIME if args.start_time is None else args.start_time
    bar = Progress(f'vaa sim {sc.name}', duration)
    try:
        stack = None
        if args.stack == 'paper':
            from vaa_sim.paper_stack import EstimatorControllerStack
            stack = EstimatorControllerStack()
        result = ros_batch.run_batch(sc, duration, args.seed, args.output, flight_stack=stack,
                                     start_time=start, progress=bar.update)
    finally:
        bar.close()
    print(f'{sc.name}: {result.sim_time:.1f} s simulated in {result.wall_time:.1f} s '
          f'({result.real_time_factor:.1f}x real time), seed {args.seed}')
    print(f'bag: {args.output} ({sum(result.counts.values())} messages)')
    for topic, count in result.counts.items():
        print(f'  {topic:20s} {count:7d}  ({count / result.sim_time:6.1f} Hz)')
    state = 'crashed' if result.crashed else ('landed' if result.landed else 'airborne')
    print(f'vehicle at the end: {state}')
    return 0
