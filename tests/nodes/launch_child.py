"""Test process for the launcher tests: behaves as told, then runs until SIGINT.

Usage: launch_child.py [options] [extra ...] [--ros-args ...]
Everything from ``--ros-args`` on is printed (``ros-args: ...``) and otherwise
ignored; ``extra`` positionals (the recorder's output directory) too.
Without --exit-after it runs until SIGINT and then exits 0.
"""

from __future__ import annotations

import argparse
import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path


def alive(pid: int) -> bool:
    """Whether ``pid`` is a live process (a zombie counts as dead)."""
    try:
        stat = Path(f'/proc/{pid}/stat').read_text()
    except OSError:
        return False
    return stat.rsplit(')', 1)[1].split()[0] not in ('Z', 'X')


def main() -> int:
    """Do what the options say."""
    argv = sys.argv[1:]
    ros_args = argv[argv.index('--ros-args'):] if '--ros-args' in argv else []
    argv = argv[:len(argv) - len(ros_args)]
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument('extra', nargs='*')
    parser.add_argument('--wait-for', metavar='FILE',
                        help='first wait (up to 30 s) until FILE exists')
    parser.add_argument('--pidfile', help='append the pid to this file once running (its '
                        'signal dispositions set, waiting for SIGINT)')
    parser.add_argument('--lines', type=int, default=0, help='print N numbered lines at start')
    parser.add_argument('--exit-after', type=float, help='exit after S seconds')
    parser.add_argument('--exit-code', type=int, default=0)
    parser.add_argument('--fail-runs', type=int, default=-1,
                        help='with --counter: runs 1..K exit 1 at once, later runs stay up')
    parser.add_argument('--counter', help='file counting the runs')
    parser.add_argument('--ignore-sigint', action='store_true')
    parser.add_argument('--ignore-sigterm', action='store_true')
    parser.add_argument('--spawn-child', metavar='PIDFILE',
                        help='start a sleeping grandchild and append its pid to PIDFILE')
    parser.add_argument('--echo-stdin', action='store_true',
                        help='print "got: LINE" for each stdin line; exit 0 at EOF')
    parser.add_argument('--check-stopped', metavar='PIDFILE',
                        help='on SIGINT, write to --result which pids of PIDFILE still run')
    parser.add_argument('--result', help='JSON result file of --check-stopped')
    parser.add_argument('--say', metavar='TEXT', help='print TEXT on stderr after --say-after')
    parser.add_argument('--say-after', type=float, default=0.0, metavar='S')
    parser.add_argument('--stop-log', metavar='FILE',
                        help='on SIGINT append "TAG sigint T" to FILE, take --stop-delay s, '
                             'then append "TAG exit T" (T: CLOCK_MONOTONIC, shared by processes)')
    parser.add_argument('--tag', default='child', help='name used in --stop-log')
    parser.add_argument('--stop-delay', type=float, default=0.0, metavar='S')
    args = parser.parse_args(argv)
    if args.wait_for:
        deadline = time.monotonic() + 30.0
        while not Path(args.wait_for).exists() and time.monotonic() < deadline:
            time.sleep(0.02)
    print(f'ros-args: {" ".join(ros_args)}', flush=True)
    print(f'extra: {" ".join(args.extra)}', flush=True)
    if args.spawn_child:
        grandchild = subprocess.Popen([sys.executable, '-c', 'import time; time.sleep(600)'])
        with open(args.spawn_child, 'a') as f:
            f.write(f'{grandchild.pid}\n')
    for i in range(1, args.lines + 1):
        print(f'line {i}', flush=True)
    print('a line on stderr', file=sys.stderr, flush=True)
    if args.say:
        time.sleep(args.say_after)
        print(args.say, file=sys.stderr, flush=True)
    if args.counter:
        path = Path(args.counter)
        runs = int(path.read_text()) + 1 if path.exists() else 1
        path.write_text(str(runs))
        if runs <= args.fail_runs:
            print(f'run {runs}: failing', flush=True)
            return 1
    if args.ignore_sigint:
        signal.signal(signal.SIGINT, signal.SIG_IGN)
    if args.ignore_sigterm:
        signal.signal(signal.SIGTERM, signal.SIG_IGN)
    if args.echo_stdin:
        for line in sys.stdin:
            print(f'got: {line.rstrip()}', flush=True)
        return 0
    deadline = time.monotonic() + args.exit_after if args.exit_after is not None else None
    if args.pidfile:             # last: a test that saw the pid may signal at once
        with open(args.pidfile, 'a') as f:
            f.write(f'{os.getpid()}\n')
    try:
        while deadline is None or time.monotonic() < deadline:
            time.sleep(0.05)
    except KeyboardInterrupt:
        if args.check_stopped:
            pids = [int(p) for p in Path(args.check_stopped).read_text().split()]
            Path(args.result).write_text(json.dumps({
                'pids': pids, 'alive': [p for p in pids if alive(p)], 'extra': args.extra}))
        if args.stop_log:
            with open(args.stop_log, 'a') as f:
                f.write(f'{args.tag} sigint {time.monotonic():.6f}\n')
            time.sleep(args.stop_delay)
            with open(args.stop_log, 'a') as f:
                f.write(f'{args.tag} exit {time.monotonic():.6f}\n')
        print('stopping on SIGINT', flush=True)
        return 0
    print(f'exiting with code {args.exit_code}', flush=True)
    return args.exit_code


if __name__ == '__main__':
    sys.exit(main())
