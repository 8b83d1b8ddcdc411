"""``vaa bench bag``: recorder throughput and loss, and play timing error (prints numbers).

Three runs, each with real processes on a private ROS_DOMAIN_ID:

1. graph rates: ``vaa_ros2cli.bag.ros_load --profile graph`` (every stream
   of the simulated graph at its rate and QoS, real message types: about
   2000 messages/s) is recorded by ``ros2 bag record`` (another process);
2. 5 kHz: one best-effort sensor_msgs/Imu stream at 5 kHz, recorded alike;
3. play timing: the graph bag of run 1 is played by ``ros2 bag play`` and
   recorded again; each message's recorded publish time (the middleware's
   source timestamp, taken inside the player's publish call) is compared
   with its scheduled time, i.e. its original log time shifted by the
   median offset: the error is the scheduling jitter, not the fixed latency.

Loss = published (counted by the publisher process) minus found in the bag
(read back with :func:`vaa_bag.iter_messages`); the recorder's own
count of received/written/lost is printed next to it. Targets: zero loss at
the graph rate and at 5 kHz, median play timing error under 1 ms.
"""

from __future__ import annotations

import argparse
import json
import os
import random
import re
import signal
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path
from typing import Any

from vaa_bag import iter_messages
from vaa_ros2cli.bag.load_profiles import PROFILES, total_rate

_TOTAL = re.compile(r'Total: received (\d+), written (\d+), lost (\d+)')
_PLAYED = re.compile(r'timing error median ([\d.]+) us, p99 ([\d.]+) us')


def add_parser(targets: argparse._SubParsersAction) -> None:
    """Register the ``bag`` target of ``vaa bench``."""
    p = targets.add_parser(
        'bag', help='recorder throughput and loss (graph rates, 5 kHz), play timing error',
        description=__doc__.split('\n\n', 1)[1],
        formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument('--duration', type=float, default=10.0,
                   help='seconds of publishing per recording run (default 10)')
    p.add_argument('--domain-id', type=int, default=None,
                   help='ROS_DOMAIN_ID to run on (default: a random one in 150-229)')
    p.add_argument('--keep', metavar='DIR', default=None,
                   help='keep the bags in DIR (must not exist) instead of a temporary directory')
    p.set_defaults(func=bench_bag)


def _cpu_seconds(pid: int) -> float | None:
    """User + system CPU time of a live process [s] (Linux /proc), or None."""
    try:
        fields = Path(f'/proc/{pid}/stat').read_text().rsplit(')', 1)[1].split()
        return (int(fields[11]) + int(fields[12])) / os.sysconf('SC_CLK_TCK')
    except (OSError, IndexError, ValueError):
        return None


def _start(args: list[str], env: dict[str, str]) -> subprocess.Popen:
    return subprocess.Popen(args, env=env, stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                            text=True)


def _stop(proc: subprocess.Popen, timeout: float = 60.0) -> tuple[str, str]:
    if proc.poll() is None:
        proc.send_signal(signal.SIGINT)
    try:
        return proc.communicate(timeout=timeout)
    except subprocess.TimeoutExpired:
        proc.kill()
        return proc.communicate()


def _recorder(bag: Path, topics: list[str], env: dict[str, str]) -> subprocess.Popen:
    return _start([sys.executable, '-m', 'vaa_ros2cli.bag', 'record', '-o', str(bag),
                   '--topics', *topics], env)


def _record_run(profile: str, bag: Path, duration: float, env: dict[str, str]) -> dict[str, Any]:
    """Record one load profile; return counts, throughput and the recorder's CPU use."""
    topics = [s.topic for s in PROFILES[profile]]
    recorder = _recorder(bag, topics, env)
    load = _start([sys.executable, '-m', 'vaa_ros2cli.bag.ros_load', '--profile', profile,
                   '--duration', str(duration)], env)
    cpu_start = None
    deadline = time.monotonic() + duration + 60
    while load.poll() is None and time.monotonic() < deadline:
        if cpu_start is None:
            cpu_start = _cpu_seconds(recorder.pid)
        time.sleep(0.1)
    load_out, load_err = _stop(load, timeout=10)
    time.sleep(1.0)
    cpu_end = _cpu_seconds(recorder.pid)
    rec_out, rec_err = _stop(recorder)
    if load.returncode != 0 or recorder.returncode != 0:
        raise RuntimeError(f'{profile} run failed: load rc {load.returncode} '
                           f'{load_err.strip()[-300:]} | recorder rc {recorder.returncode} '
                           f'{rec_err.strip()[-300:]}')
    report = json.loads(load_out.strip().splitlines()[-1])
    found: dict[str, int] = {}
    size = 0
    for message in iter_messages(bag):
        found[message.topic] = found.get(message.topic, 0) + 1
        size += len(message.data)
    published = report['published']
    match = _TOTAL.search(rec_out)
    return {
        'published': sum(published.values()), 'found': sum(found.values()),
        'lost': sum(max(0, n - found.get(t, 0)) for t, n in published.items()),
        'recorder': tuple(int(x) for x in match.groups()) if match else None,
        'seconds': report['seconds'], 'bytes': size,
        'cpu': (None if cpu_start is None or cpu_end is None
                else (cpu_end - cpu_start) / report['seconds']),
        'late_ms': report['max_late_ms'],
    }


def _play_run(source: Path, bag: Path, env: dict[str, str]) -> dict[str, Any]:
    """Play ``source`` into a recorder; return the timing errors [ns] and the player's line."""
    original: dict[str, list[int]] = {}
    for message in iter_messages(source):
        original.setdefault(message.topic, []).append(message.log_time_ns)
    recorder = _recorder(bag, list(original), env)
    player = _start([sys.executable, '-m', 'vaa_ros2cli.bag', 'play', str(source), '-d', '3'],
                    env)
    try:
        play_out, play_err = player.communicate(timeout=600)
    finally:
        if player.poll() is None:
            player.kill()
    time.sleep(1.0)
    rec_out, rec_err = _stop(recorder)
    if player.returncode != 0 or recorder.returncode != 0:
        raise RuntimeError(f'play run failed: player {play_err.strip()[-300:]} | recorder '
                           f'{rec_err.strip()[-300:]}')
    replayed: dict[str, list[int]] = {}
    for message in iter_messages(bag):
        replayed.setdefault(message.topic, []).append(message.publish_time_ns)
    offsets = []
    mismatched = 0
    for topic, logs in original.items():
        sent = replayed.get(topic, [])
        if len(sent) != len(logs):
            mismatched += abs(len(logs) - len(sent))
            continue
        offsets.extend(p - log for p, log in zip(sent, logs, strict=True))
    center = statistics.median(offsets)
    errors = sorted(abs(o - center) for o in offsets)
    match = _PLAYED.search(play_out)
    return {'messages': len(errors), 'mismatched': mismatched,
            'median_ns': statistics.median(errors),
            'p99_ns': errors[min(len(errors) - 1, int(0.99 * len(errors)))],
            'max_ns': errors[-1],
            'player_us': tuple(float(x) for x in match.groups()) if match else None}


def _line(label: str, run: dict[str, Any]) -> str:
    rec = run['recorder']
    rec_text = (f'recorder: received {rec[0]}, written {rec[1]}, lost {rec[2]}' if rec
                else 'recorder summary missing')
    cpu = '' if run['cpu'] is None else f', recorder CPU {100 * run["cpu"]:.0f}% of a core'
    return (f'  {label}: published {run["published"]}, in the bag {run["found"]}, lost '
            f'{run["lost"]} ({rec_text})\n'
            f'      throughput {run["found"] / run["seconds"]:.0f} msg/s, '
            f'{run["bytes"] / run["seconds"] / 1e6:.2f} MB/s of CDR{cpu}; publisher at most '
            f'{run["late_ms"]:.1f} ms behind schedule')


def bench_bag(args: argparse.Namespace) -> int:
    """Run the three measurements and print them."""
    env = dict(os.environ)
    domain = args.domain_id if args.domain_id is not None else random.SystemRandom().randint(
        150, 229)
    env['ROS_DOMAIN_ID'] = str(domain)
    env['PYTHONUNBUFFERED'] = '1'
    graph_streams = PROFILES['graph']
    print(f'vaa bench bag: publishers and recorder in separate processes, ROS_DOMAIN_ID '
          f'{domain}, {args.duration:.0f} s per recording', flush=True)
    with tempfile.TemporaryDirectory() as tmp:
        root = Path(args.keep) if args.keep else Path(tmp)
        if args.keep:
            root.mkdir(parents=True, exist_ok=False)
        graph = _record_run('graph', root / 'graph', args.duration, env)
        print(_line(f'graph rates ({len(graph_streams)} topics, {total_rate("graph"):.0f} '
                    'msg/s)', graph), flush=True)
        fast = _record_run('5khz', root / 'fast', args.duration, env)
        print(_line('5 kHz stream (sensor_msgs/Imu, best effort)', fast), flush=True)
        play = _play_run(root / 'graph', root / 'replayed', env)
        player = play['player_us']
        player_text = (f'; the player\'s own lateness: median {player[0]:.0f} us, p99 '
                       f'{player[1]:.0f} us' if player else '')
        print(f'  play timing error ({play["messages"]} messages of the graph bag, recorded '
              f'source time vs schedule): median {play["median_ns"] / 1e6:.3f} ms, p99 '
              f'{play["p99_ns"] / 1e6:.3f} ms, max {play["max_ns"] / 1e6:.1f} ms'
              + (f' ({play["mismatched"]} messages unmatched)' if play['mismatched'] else '')
              + player_text)
    ok = graph['lost'] == 0 and fast['lost'] == 0 and play['median_ns'] < 1e6
    print(f'  targets (zero loss at graph rate and 5 kHz, median play error < 1 ms): '
          f'{"met" if ok else "NOT met"}')
    return 0
