"""``vaa bench``: speed benchmarks that print numbers (never pass/fail).

vaa bench sim         batch simulator speed as a multiple of real time
vaa bench estimator   estimator time per step vs Mahony, replay time
vaa bench foreign     estimator accuracy on vehicles it was not tuned for (vaa_tools.foreign)
vaa bench controller  velocity-step and figure-eight tracking vs a PID baseline
vaa bench bag         recorder throughput and loss, play timing error
vaa bench graph       the live simulation graph: CPU per process, latency, real-time factor
vaa bench logs        the estimator on real PX4/ArduPilot logs vs the autopilot and ahrs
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
    e = targets.add_parser(
        'estimator', help='estimator microseconds per 200 Hz step vs Mahony; replay time',
        description='Simulate a scenario, then on the same IMU/mag/mocap data time the '
                    'av_estimator core (both coupled filters, mag and mocap handling) per IMU '
                    'step and the ahrs Mahony MARG filter per sample, each in a loop that only '
                    'feeds it the decoded inputs, and time `vaa replay` of '
                    'the whole bag, with where its time goes (read, filters, mocap velocity, '
                    'write). Targets: ours at most half of Mahony; a 60 s replay < 2 s.',
        formatter_class=argparse.ArgumentDefaultsHelpFormatter)
    e.add_argument('--scenario', default='figure8')
    e.add_argument('--duration', type=float, default=60.0)
    e.add_argument('--seed', type=int, default=1)
    e.add_argument('--repeat', type=int, default=3, help='timed passes (best is reported)')
    e.set_defaults(func=bench_estimator)
    f = targets.add_parser(
        'foreign', help='estimator accuracy on the foreign-vehicle set vs Mahony and Madgwick',
        description='For each flight (foreign_* scenarios: started in the air, 3 m/s gusty '
                    'wind, IMU biases 0.1 m/s^2 and 0.01 rad/s) and vehicle (light: -30 %% '
                    'mass, c x2, rotor-speed drag; heavy: +30 %% mass, c x0.5), batch-simulate '
                    'with the truth-fed autopilot, replay /uav/imu, /uav/mag and '
                    '/uav/mocap/pose with the default estimator parameters (or --params) and '
                    'print, after 10 s: tilt and yaw RMS [deg], the Mahony and Madgwick tilt '
                    'RMS on the same data, the yaw RMS after the mocap is lost (15 s), the '
                    'wind RMS [m/s] and the drag coefficient c [s/m] at 30 s and at the end.',
        formatter_class=argparse.ArgumentDefaultsHelpFormatter)
    f.add_argument('--flights', default='hover,figure8,aggressive,mocap_lost',
                   help='comma-separated flights')
    f.add_argument('--vehicles', default='light,heavy', help='comma-separated vehicles')
    f.add_argument('--seeds', default='11', help='comma-separated seeds')
    f.add_argument('--params', type=Path, default=None, help='estimator parameter YAML')
    f.add_argument('--jobs', type=int, default=2, help='cases run in parallel')
    f.set_defaults(func=bench_foreign)
    from vaa_tools import bag_bench, controller_bench, graph_bench, logs_bench
    controller_bench.add_parser(targets)
    bag_bench.add_parser(targets)
    graph_bench.add_parser(targets)
    logs_bench.add_parser(targets)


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


def bench_estimator(args: argparse.Namespace) -> int:
    """Print estimator timing next to the Mahony baseline on the same data."""
    import time

    from vaa_estimator.ros_replay import replay, time_core
    from vaa_sim import ros_batch, scenario
    from vaa_tools.baseline import run_mahony

    sc = scenario.load(args.scenario)
    with tempfile.TemporaryDirectory() as tmp:
        bag = Path(tmp) / 'sim'
        ros_batch.run_batch(sc, args.duration, args.seed, bag)
        topics = {'imu': '/uav/imu', 'mag': '/uav/mag', 'mocap': '/uav/mocap/pose',
                  'esc': '/uav/esc'}
        replays, in_replay, splits = [], [], []
        for i in range(args.repeat):
            t0 = time.perf_counter()
            result = replay(bag, Path(tmp) / f'est{i}', topics)
            replays.append(time.perf_counter() - t0)
            in_replay.append(result.core_us_per_step)
            splits.append(result.split)
        ours = [time_core(bag, topics) for _ in range(args.repeat)]
        mahony = [run_mahony(bag)[1] for _ in range(args.repeat)]
    print(f'vaa bench estimator: scenario {sc.name}, {args.duration:.0f} s, '
          f'{result.counts["/uav/estimator/state"]} IMU steps, best of {args.repeat}')
    print(f'  av_estimator core (2 coupled filters): {min(ours):6.1f} us per step '
          f'({min(in_replay):.1f} inside the replay, between bag writes)')
    print(f'  ahrs Mahony MARG (attitude only)     : {min(mahony):6.1f} us per sample')
    print(f'  ratio ours / Mahony                  : {min(ours) / min(mahony):6.2f} '
          '(target <= 0.5)')
    best = min(range(len(replays)), key=replays.__getitem__)
    split = ', '.join(f'{name} {seconds:.2f} s' for name, seconds in splits[best].items())
    print(f'  vaa replay of {result.duration:.0f} s: {replays[best]:.2f} s (target < 2 s): '
          f'{split}')
    return 0


def bench_foreign(args: argparse.Namespace) -> int:
    """Print the foreign-vehicle table."""
    import concurrent.futures

    from vaa_tools import foreign

    try:
        flights = [x for x in args.flights.split(',') if x]
        vehicles = [x for x in args.vehicles.split(',') if x]
        seeds = [int(x) for x in args.seeds.split(',') if x]
    except ValueError:
        print('vaa bench foreign: error: --seeds must be integers', file=__import__('sys').stderr)
        return 2
    bad = ([f for f in flights if f not in foreign.FLIGHTS]
           + [v for v in vehicles if v not in foreign.VEHICLES])
    if bad or not (flights and vehicles and seeds) or args.jobs < 1:
        print(f'vaa bench foreign: error: unknown or empty choice {bad}; flights: '
              f'{list(foreign.FLIGHTS)}, vehicles: {list(foreign.VEHICLES)}',
              file=__import__('sys').stderr)
        return 2
    cases = [(fl, v, s, None, args.params) for fl in flights for v in vehicles for s in seeds]
    with concurrent.futures.ProcessPoolExecutor(max_workers=args.jobs) as pool:
        results = list(pool.map(foreign.run_case_args, cases))
    rows = [foreign.HEADER, *foreign.table_rows(results)]
    widths = [max(len(r[i]) for r in rows) for i in range(len(foreign.HEADER))]
    print('vaa bench foreign: default estimator on vehicles it was not tuned for; '
          'deg, m/s, s/m; after 10 s')
    for r in rows:
        print('  ' + '  '.join(c.rjust(w) for c, w in zip(r, widths, strict=True)))
    return 0
