"""``vaa import ulog|dataflash LOG -o BAG``: a PX4 or ArduPilot flight log as a rosbag2 bag.

The readers live in :mod:`vaa_tools.log_import`; this module parses the
command line, prints the warnings and the ``ros2 bag info`` summary of the
result, and turns every failure into one line ``vaa import: error: ...``
with exit code 1.
"""

from __future__ import annotations

import argparse
import sys
import time
from collections.abc import Callable
from pathlib import Path
from typing import TYPE_CHECKING, TextIO

from vaa_tools.progress import Progress

if TYPE_CHECKING:
    from vaa_tools.log_import.flight_log import FlightLog

#: Share of the progress bar spent reading the log (the rest: writing the bag).
_READ_SHARE = 0.6


def add_parser(sub: argparse._SubParsersAction) -> None:
    """Register ``vaa import``."""
    p = sub.add_parser(
        'import', help='import a PX4 ULog or ArduPilot DataFlash log as a bag',
        description='Convert a flight log into a rosbag2 MCAP bag (metadata v9) that vaa replay '
                    'reads: /uav/imu, /uav/mag, /uav/gps/velocity, /uav/gps/fix, /uav/esc, '
                    '/uav/mocap/pose and the autopilot\'s own estimate as /reference/odom, in '
                    'REP 103 frames (map ENU, base_link FLU), stamped with the log\'s boot time. '
                    'Exit 1 with a one-line error for a file that is not such a log, a log '
                    'without IMU or with an IMU below 50 Hz, or an existing output.')
    kinds = p.add_subparsers(dest='kind', metavar='KIND')
    kinds.required = True
    for kind, what, suffix in (('ulog', 'PX4 ULog (pyulog)', '.ulg'),
                               ('dataflash', 'ArduPilot DataFlash binary log (pymavlink)',
                                '.bin')):
        k = kinds.add_parser(
            kind, help=f'import a {what}',
            description=f'Import a {what} into a bag. Topics too slow to use are skipped '
                        'with a warning (magnetometer or GPS below 1 Hz); a log without GPS '
                        'imports fine (the replay is then attitude-only). The parameters the '
                        'replay needs (GPS delay, magnetic declination) go into metadata.yaml '
                        'custom_data (vaa.import.*).')
        k.add_argument('log', type=Path, metavar=f'LOG{suffix}', help='the flight log')
        k.add_argument('-o', '--output', type=Path, required=True, metavar='BAG',
                       help='bag directory to create (must not exist)')
        k.add_argument('--start', type=float, default=None, metavar='S',
                       help='keep from S seconds after the log\'s first sample')
        k.add_argument('--end', type=float, default=None, metavar='S',
                       help='keep until S seconds after the log\'s first sample')
        k.set_defaults(func=run)


def _error(text: str) -> int:
    print(f'vaa import: error: {" ".join(str(text).split())}', file=sys.stderr)
    return 1


def custom_data(log: FlightLog, source: str, start: float | None, end: float | None,
                duration: float) -> dict[str, str]:
    """metadata.yaml ``custom_data`` of an imported log (``vaa.import.*``, strings).

    ``start``/``end`` are the window asked for [s since the log's first
    sample], ``duration`` [s] the whole log's.
    """
    data = {
        'vaa.import.source': source,
        'vaa.import.autopilot': log.autopilot,
        'vaa.import.firmware': log.firmware,
        'vaa.import.hardware': log.hardware,
        'vaa.import.esc_source': log.esc.kind if log.esc is not None else 'none',
    }
    if log.gps_delay_s is not None:
        data['vaa.import.gps_delay_s'] = repr(float(log.gps_delay_s))
    if log.mag_declination_rad is not None:
        data['vaa.import.mag_declination_rad'] = repr(float(log.mag_declination_rad))
    if log.utc_offset_s is not None:
        data['vaa.import.utc_start_s'] = f'{log.utc_offset_s + log.start_s:.6f}'
    if start is not None or end is not None:
        lo = 0.0 if start is None else start
        hi = duration if end is None else min(end, duration)
        data['vaa.import.window'] = f'{lo:g},{hi:g}'
    if log.reference_resets:
        data['vaa.import.reference_resets'] = ';'.join(
            f'{t:.3f}:{deg:.1f}' for t, deg in log.reference_resets)
    return data


def _stage(bar: Progress, lo: float, hi: float) -> Callable[[float], None] | None:
    """The progress callback of one stage (``lo`` to ``hi`` of the bar); None without a TTY."""
    if not bar.enabled:
        return None
    return lambda fraction: bar.update(lo + (hi - lo) * fraction)


def run(args: argparse.Namespace, out: TextIO | None = None) -> int:
    """Execute ``vaa import KIND``; returns the exit code."""
    from vaa_bag import BagError, summarize
    from vaa_ros2cli.bag.info import format_info
    from vaa_tools.log_import import flight_log
    from vaa_tools.log_import.ros_bag_out import write_bag

    out = out or sys.stdout
    if args.output.exists():
        return _error(f'{args.output} already exists; choose a new bag directory')
    if not args.log.is_file():
        return _error(f'{args.log}: no such file')
    wall = time.perf_counter()
    bar = Progress(f'vaa import {args.log.name}', 1.0)
    try:
        if args.kind == 'ulog':
            from vaa_tools.log_import.ulog import read_ulog as reader
        else:
            from vaa_tools.log_import.dataflash import read_dataflash as reader
        whole = reader(args.log, _stage(bar, 0.0, _READ_SHARE))
        duration = float(max(s.t_s[-1] for s in whole.streams().values() if len(s))
                         - whole.start_s)
        log = flight_log.checked(flight_log.window(whole, args.start, args.end))
        counts = write_bag(log, args.output,
                           custom_data(log, args.log.name, args.start, args.end, duration),
                           _stage(bar, _READ_SHARE, 1.0))
    except flight_log.LogImportError as exc:
        bar.close()
        return _error(str(exc))
    except BagError as exc:
        bar.close()
        return _error(f'cannot write {args.output}: {exc}')
    bar.close()
    for note in log.notes:
        print(f'vaa import: warning: {note}', file=sys.stderr)
    seconds = time.perf_counter() - wall
    print(f'{args.log.name}: {log.autopilot}, {log.firmware}, {log.hardware}; '
          f'{sum(counts.values())} messages in {seconds:.2f} s', file=out)
    for name, series in log.streams().items():
        print(f'  {name:10s} {series.source:40s} {flight_log.rate_hz(series.t_s):7.1f} Hz',
              file=out)
    summary = summarize(args.output)
    print(format_info(summary.info, summary.bag_size), file=out)
    return 0
