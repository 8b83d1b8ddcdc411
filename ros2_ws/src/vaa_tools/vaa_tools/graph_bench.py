"""``vaa bench graph``: the real simulation graph, headless, in several configurations.

Each flight runs ``scripts/launch.py graphs/sim.yaml`` as ``scripts/start.sh
--headless --scenario figure8`` would (the scenario reaches the sim node as a
parameter, the FSM reads flights/figure8.txt and quits after landing, about
25-40 s), on a private ROS_DOMAIN_ID, one flight at a time. Configurations:

  default    as start.sh runs it: lockstep sim time, process groups,
             EventsExecutor (no extra options)
  today      the old way: one process per node (launcher --no-process-groups),
             classic executor (VAA_EXECUTOR=classic), free-running simulator
             (sim lockstep: false, use_sim_time: false for every node)
  realtime   as start.sh --realtime: the simulator free-running (lockstep:
             false, use_sim_time: false), process groups as in default: the
             free-running latency targets
  foxglove   default plus start.sh --foxglove's foxglove_bridge, with a headless
             Foxglove client (vaa_tools.foxglove_viewer) subscribed to every
             channel for the whole flight, as the app showing the layout
             (not flown unless named in --configs)

Each configuration is flown idle and again with one CPU hog (a
``python3 -c 'while True: pass'`` the bench starts before the flight and kills
after it, on every exit path). ``--record`` flies each default flight of the
first load (idle, or the hog with ``--hog``; ``--repeat`` of them) once more
right after it, with the recorder (``--record DIR``): what recording costs.

Per flight:

* CPU in cores of every process the launcher started (named as in its
  ``NAME: started, pid N`` lines, each with its descendants) and of the
  launcher itself: utime + stime from /proc/PID/stat, sampled every 0.5 s,
  over the window from "every process started" to the last sample in which
  all were still alive (the first one to end, or the launcher's "stopping
  the graph", ends it); the total, and the total without the recorder;
  again over the figure-eight alone (``f8`` columns: from the first sample
  after the FSM's ``accepted 7 figure8`` line to the last before its
  ``figure8 done``), the steady flight without the processes' start-up
  (importing rclpy and numpy costs each process about a second of CPU);
* from the simulator's stats file (its parameter ``stats_file``, written at
  exit): mode, real-time factor, IMU-to-actuator latency p50/p99/max,
  control periods missed, actuator gap p99, horizontal tracking RMS, worst
  true tilt, verdict; a missing file or field is NaN and a note in the row;
* the launcher's exit code.

Results: a compact line per flight as it finishes, then a Markdown table;
``OUT/graph-bench.json`` and ``OUT/graph-bench.md`` (with the machine: CPU
model, cores, Python, rclpy, date) and per flight ``OUT/flights/LABEL/``
(the parameter file, the launcher's output ``launch.log``, the stats file).
A benchmark, not a test: exit 0 when every flight ran (safe or not), 1 when
a flight could not run, 2 on bad usage.
"""

from __future__ import annotations

import argparse
import contextlib
import ctypes
import datetime
import json
import math
import os
import platform
import queue
import re
import shutil
import signal
import statistics
import subprocess
import sys
import threading
import time
from collections.abc import Iterable, Mapping, Sequence
from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import Any

import yaml

from vaa_tools.foxglove_viewer import viewing

#: The configurations, in their default order.
CONFIGS = ('default', 'today', 'realtime', 'foxglove')
#: flown when --configs is not given
DEFAULT_CONFIGS = ('default', 'today', 'realtime')
#: the Foxglove bridge's port in the foxglove configuration (not the default 8790: a
#: start.sh --foxglove may be running)
FOXGLOVE_PORT = 8797
#: Launcher options, environment and parameter overrides of each configuration.
CONFIG_OPTIONS: dict[str, tuple[str, ...]] = {
    'default': (), 'today': ('--no-process-groups',), 'realtime': (),
    'foxglove': ('--with', 'foxglove_bridge')}
CONFIG_ENV: dict[str, dict[str, str]] = {
    'default': {}, 'today': {'VAA_EXECUTOR': 'classic'}, 'realtime': {}, 'foxglove': {}}
#: free-running on the wall clock, as ``scripts/start.sh --realtime``
_FREE_RUNNING = {'sim': {'ros__parameters': {'lockstep': False, 'publish_clock': False}},
                 '/**': {'ros__parameters': {'use_sim_time': False}}}
#: the old graph had no take-off check of the graph's speed (it could not pass it: its
#: controller answered most IMU samples after the next one)
_TODAY = {**_FREE_RUNNING,
          'ground_station_fsm': {'ros__parameters': {'require_sim_at_speed': False}}}
CONFIG_PARAMS: dict[str, dict[str, Any]] = {
    'default': {}, 'today': _TODAY, 'realtime': _FREE_RUNNING,
    'foxglove': {'foxglove_bridge': {'ros__parameters': {'port': FOXGLOVE_PORT}}}}
#: The simulator mode each configuration should report in its stats file.
CONFIG_MODE = {'default': 'lockstep', 'today': 'realtime', 'realtime': 'realtime',
               'foxglove': 'lockstep'}

SCENARIO = 'figure8'
SAMPLE_PERIOD = 0.5          # [s] between /proc samples
LAUNCHER = 'launcher'        # the name of the launcher's own row
RECORDER = 'recorder'        # the launcher's name of the bag recorder

#: Fields of the simulator's stats file that the tables show (dotted: nested).
STATS_FIELDS = ('mode', 'sim_time', 'wall_time', 'real_time_factor', 'control_periods',
                'periods_missed', 'lockstep_timeouts', 'latency_ms.p50', 'latency_ms.p99',
                'latency_ms.max', 'actuator_gap_ms_p99', 'worst_tilt_deg', 'tracking_rms_m',
                'ground_contacts_outside_landing', 'unsafe', 'verdict')
_TEXT_FIELDS = ('mode', 'verdict')
_BOOL_FIELDS = ('unsafe',)

_STARTED = re.compile(r'^\[launch\]\s+(?P<name>\S+): started(?: \(restart \d+\))?, '
                      r'pid (?P<pid>\d+)\s*$')
_STOPPING = re.compile(r'^\[launch\]\s+stopping the graph')
#: The FSM's lines that open and close the figure-eight (the "during the figure-eight" window).
_FIGURE8_START = re.compile(r'^accepted 7 figure8 \(')
_FIGURE8_END = re.compile(r'^figure8 done')
_STOPPED = re.compile(r'^\[launch\]\s+stopped after [\d.]+ s, exit code \d+: (?P<why>.+)$')
_KEPT = re.compile(r'^# parameter files written to (?P<dir>.+) \(kept\)\s*$')
_PR_SET_PDEATHSIG = 1
NAN = float('nan')


# --------------------------------------------------------------------------------------------
# Pure parts: launcher lines, /proc, CPU arithmetic, stats file, tables


def parse_started(line: str) -> tuple[str, int] | None:
    """``[launch]   sim: started, pid 42`` -> ``('sim', 42)``; any other line -> None."""
    match = _STARTED.match(line.rstrip('\r\n'))
    return (match['name'], int(match['pid'])) if match else None


def is_stopping(line: str) -> bool:
    """Whether a launcher line says the graph is being stopped."""
    return bool(_STOPPING.match(line))


def figure8_marker(line: str) -> str | None:
    """``'start'`` / ``'end'`` for the FSM's figure-eight lines (accepted, done), else None."""
    if _FIGURE8_START.match(line):
        return 'start'
    if _FIGURE8_END.match(line):
        return 'end'
    return None


def phase_samples(samples: Sequence[Sample], start: int | None, end: int | None
                  ) -> list[Sample]:
    """The samples of a phase; [] when it did not both begin and end.

    From index ``start`` (the first sample taken after the phase began) to
    the last one before index ``end`` (the first one after it ended).
    """
    if start is None or end is None or end - start < 2:
        return []
    return list(samples[start:end])


def failure_reason(line: str) -> str | None:
    """What the launcher's last line blames (``sim died: exit code 1``), or None."""
    match = _STOPPED.match(line.rstrip('\r\n'))
    return match['why'] if match else None


def count_dry_run(text: str) -> tuple[int, str | None]:
    """The number of processes in ``launch.py --dry-run`` output, and the folder it kept."""
    count, kept = 0, None
    for line in text.splitlines():
        match = _KEPT.match(line)
        if match:
            kept = match['dir']
        elif line.startswith('# '):
            count += 1
    return count, kept


@dataclass(frozen=True)
class ProcStat:
    """What the bench needs of /proc/PID/stat."""

    pid: int
    comm: str
    state: str
    ppid: int
    cpu: float              # utime + stime [s]


def parse_proc_stat(text: str, clock_ticks: int | None = None) -> ProcStat:
    """Parse the one line of /proc/PID/stat (the command name may hold spaces and ')').

    Raises:
        ValueError: not a stat line.
    """
    ticks = clock_ticks or os.sysconf('SC_CLK_TCK')
    head, sep, rest = text.rpartition(')')
    if not sep or ' (' not in head:
        raise ValueError(f'not a /proc/PID/stat line: {text[:60]!r}')
    pid, comm = head.split(' (', 1)
    fields = rest.split()
    # fields after the name: state(3) ppid(4) ... utime(14) stime(15), numbered from 1
    return ProcStat(int(pid), comm, fields[0], int(fields[1]),
                    (int(fields[11]) + int(fields[12])) / ticks)


def read_proc_stats(root: Path = Path('/proc')) -> dict[int, ProcStat]:
    """Every live (not zombie) process of the machine."""
    ticks = os.sysconf('SC_CLK_TCK')
    out = {}
    for entry in os.scandir(root):
        if not entry.name.isdigit():
            continue
        try:
            stat = parse_proc_stat(Path(entry.path, 'stat').read_text(), ticks)
        except (OSError, ValueError, IndexError):
            continue                     # exited meanwhile
        if stat.state not in ('Z', 'X'):
            out[stat.pid] = stat
    return out


def attribute(procs: Mapping[int, ProcStat], tracked: Mapping[int, str]) -> dict[int, str]:
    """The name each process counts for, by pid.

    A tracked pid counts for its own name, a descendant of one for its nearest
    tracked ancestor's; processes outside the tracked trees are left out.
    """
    owner: dict[int, str] = {}
    for pid in procs:
        cur, steps = pid, 0
        while cur in procs and cur not in tracked and steps < 512:
            cur, steps = procs[cur].ppid, steps + 1
        if cur in tracked:
            owner[pid] = tracked[cur]
    return owner


@dataclass
class Sample:
    """CPU seconds of the tracked processes at one wall time."""

    t: float                                  # monotonic [s]
    cpu: dict[int, float]                     # pid -> utime + stime [s]
    owner: dict[int, str]                     # pid -> the name it counts for


def take_sample(tracked: Mapping[int, str], now: float | None = None) -> tuple[Sample, bool]:
    """Sample the tracked processes and their descendants; also whether all tracked ones live."""
    procs = read_proc_stats()
    t = time.monotonic() if now is None else now
    owner = attribute(procs, tracked)
    complete = all(pid in procs for pid in tracked)
    return Sample(t, {p: procs[p].cpu for p in owner}, owner), complete


def cores_per_name(samples: Sequence[Sample]) -> tuple[dict[str, float], float]:
    """CPU cores of each name between the first and the last sample, and the window [s].

    A pid present in the first sample counts from its value there; one that
    appeared later counts from zero (all its CPU time is inside the window);
    each pid counts up to its last value in the samples.
    """
    if len(samples) < 2:
        return {}, 0.0
    first, window = samples[0], samples[-1].t - samples[0].t
    if window <= 0:
        return {}, 0.0
    last: dict[int, float] = {}
    owner: dict[int, str] = {}
    for s in samples:
        last.update(s.cpu)
        owner.update(s.owner)
    seconds: dict[str, float] = {}
    for name in first.owner.values():
        seconds.setdefault(name, 0.0)
    for pid, value in last.items():
        used = value - first.cpu.get(pid, 0.0)
        seconds[owner[pid]] = seconds.get(owner[pid], 0.0) + max(used, 0.0)
    return {n: s / window for n, s in seconds.items()}, window


def totals(cores: Mapping[str, float]) -> tuple[float, float]:
    """The total cores, and the total without the recorder."""
    total = sum(cores.values())
    return total, total - cores.get(RECORDER, 0.0)


def _lookup(data: Mapping[str, Any], dotted: str) -> Any:
    value: Any = data
    for key in dotted.split('.'):
        if not isinstance(value, Mapping) or key not in value:
            raise KeyError(dotted)
        value = value[key]
    return value


def read_stats(path: Path) -> tuple[dict[str, Any], list[str]]:
    """The simulator's stats file: every field of :data:`STATS_FIELDS`, and notes.

    Numbers that are missing or not numbers are NaN, text fields None, and
    each problem is a note ('stats: no file', 'stats: missing latency_ms.p99').
    """
    values: dict[str, Any] = {f: (None if f in _TEXT_FIELDS + _BOOL_FIELDS else NAN)
                              for f in STATS_FIELDS}
    try:
        data = json.loads(Path(path).read_text(encoding='utf-8'))
    except FileNotFoundError:
        return values, ['stats: no file (sim without stats_file support?)']
    except (OSError, ValueError) as error:
        return values, [f'stats: unreadable ({error})']
    if not isinstance(data, dict):
        return values, ['stats: not a JSON object']
    missing, bad, empty = [], [], []
    for name in STATS_FIELDS:
        try:
            value = _lookup(data, name)
        except KeyError:
            missing.append(name)
            continue
        if name in _TEXT_FIELDS:
            values[name] = None if value is None else str(value)
        elif name in _BOOL_FIELDS:
            if isinstance(value, bool):
                values[name] = value
            else:
                bad.append(name)
        elif isinstance(value, bool) or not isinstance(value, int | float):
            bad.append(name)
        else:
            values[name] = float(value)
            if math.isnan(values[name]):
                empty.append(name)
    notes = []
    if missing:
        notes.append('stats: missing ' + ', '.join(missing))
    if bad:
        notes.append('stats: not a number ' + ', '.join(bad))
    if empty:
        notes.append('stats: NaN ' + ', '.join(empty))
    return values, notes


@dataclass
class Flight:
    """One flight's configuration and results (one row)."""

    label: str
    config: str
    load: str                                  # 'idle' or 'hog'
    run: int = 1
    record: bool = False
    ran: bool = False                          # every process started and a window measured
    launcher_rc: int | None = None
    window_s: float = NAN
    cores: dict[str, float] = field(default_factory=dict)
    cores_total: float = NAN
    cores_without_recorder: float = NAN
    figure8_window_s: float = NAN              # the window of the figure-eight alone
    figure8_cores: dict[str, float] = field(default_factory=dict)
    figure8_cores_total: float = NAN
    figure8_cores_without_recorder: float = NAN
    stats: dict[str, Any] = field(default_factory=dict)
    notes: list[str] = field(default_factory=list)
    directory: str = ''
    speed_probe_s: float = NAN                 # speed_probe() just before the flight


#: iterations of :func:`speed_probe`'s loop
SPEED_PROBE_LOOPS = 1_000_000


def speed_probe() -> float:
    """[s] of the quickest of 3 runs of a fixed pure-Python loop: how fast the machine is now.

    The build machine is a virtual one whose speed drifts: within one run of
    ``vaa bench graph --record`` this probe took 0.056 s before the first
    flight and 0.093-0.100 s before the others. CPU figures of flights flown
    at different times compare only beside this number (or against the
    ``today`` configuration flown in the same run).
    """
    best = math.inf
    for _ in range(3):
        start = time.perf_counter()
        total = 0
        for i in range(SPEED_PROBE_LOOPS):
            total += i * i
        best = min(best, time.perf_counter() - start)
    return best


def _num(value: Any, digits: int = 2, unit: str = '') -> str:
    if value is None or (isinstance(value, float) and math.isnan(value)):
        return 'n/a'
    return f'{value:.{digits}f}{unit}'


#: Columns of the result table: (heading, function of a Flight).
COLUMNS: tuple[tuple[str, Any], ...] = (
    ('flight', lambda f: f.label),
    ('rc', lambda f: '-' if f.launcher_rc is None else str(f.launcher_rc)),
    ('window s', lambda f: _num(f.window_s, 1)),
    ('cores', lambda f: _num(f.cores_total)),
    ('w/o rec', lambda f: _num(f.cores_without_recorder)),
    ('recorder', lambda f: _num(f.cores.get(RECORDER)) if f.record else '-'),
    ('f8 cores', lambda f: _num(f.figure8_cores_total)),
    ('f8 w/o rec', lambda f: _num(f.figure8_cores_without_recorder)),
    ('mode', lambda f: f.stats.get('mode') or 'n/a'),
    ('RTF', lambda f: _num(f.stats.get('real_time_factor'), 3)),
    ('lat p50 ms', lambda f: _num(f.stats.get('latency_ms.p50'), 1)),
    ('lat p99 ms', lambda f: _num(f.stats.get('latency_ms.p99'), 1)),
    ('lat max ms', lambda f: _num(f.stats.get('latency_ms.max'), 1)),
    ('missed', lambda f: _num(f.stats.get('periods_missed'), 0)),
    ('gap p99 ms', lambda f: _num(f.stats.get('actuator_gap_ms_p99'), 1)),
    ('RMS m', lambda f: _num(f.stats.get('tracking_rms_m'), 3)),
    ('tilt deg', lambda f: _num(f.stats.get('worst_tilt_deg'), 1)),
    ('verdict', lambda f: f.stats.get('verdict') or 'n/a'),
    ('probe s', lambda f: _num(f.speed_probe_s, 3)),
    ('notes', lambda f: '; '.join(f.notes)),
)


def table_rows(flights: Iterable[Flight]) -> list[list[str]]:
    """The heading and one row of cells per flight."""
    return [[h for h, _ in COLUMNS]] + [[str(get(f)) for _, get in COLUMNS] for f in flights]


def text_table(flights: Sequence[Flight]) -> str:
    """The table with aligned columns (stdout)."""
    rows = table_rows(flights)
    widths = [max(len(r[i]) for r in rows) for i in range(len(rows[0]))]
    return '\n'.join('  '.join(c.ljust(w) for c, w in zip(r, widths, strict=True)).rstrip()
                     for r in rows)


def compact_line(cells: Sequence[str]) -> str:
    """One row of the table in fixed-width columns (printed as flights finish)."""
    widths = [22] + [max(len(h), 6) for h, _ in COLUMNS[1:-1]]
    return '  '.join(c.ljust(w) for c, w in zip(cells, [*widths, 0], strict=True)).rstrip()


def _md_cell(text: str) -> str:
    return text.replace('|', '\\|').replace('\n', ' ')


def markdown_table(rows: Sequence[Sequence[str]]) -> str:
    """A GitHub Markdown table of ``rows`` (the first is the heading)."""
    lines = ['| ' + ' | '.join(_md_cell(c) for c in rows[0]) + ' |',
             '|' + '|'.join('---' for _ in rows[0]) + '|']
    lines += ['| ' + ' | '.join(_md_cell(c) for c in r) + ' |' for r in rows[1:]]
    return '\n'.join(lines)


def process_rows(flights: Sequence[Flight], figure8: bool = False) -> list[list[str]]:
    """Cores per process name: a row per flight, a column per name (the launcher first).

    ``figure8``: over the figure-eight window instead of the whole flight.
    """
    def cores(f: Flight) -> dict[str, float]:
        return f.figure8_cores if figure8 else f.cores

    names: list[str] = []
    for f in flights:
        for n in cores(f):
            if n not in names:
                names.append(n)
    names.sort(key=lambda n: (n != LAUNCHER, n == RECORDER, n))
    rows = [['flight', *names, 'total']]
    for f in flights:
        c = cores(f)
        rows.append([f.label, *(_num(c.get(n)) if n in c else '-' for n in names),
                     _num(f.figure8_cores_total if figure8 else f.cores_total)])
    return rows


def summary_rows(flights: Sequence[Flight]) -> list[list[str]]:
    """Medians over the repeats of each configuration and load (flights that ran)."""
    keys: list[tuple[str, str, bool]] = []
    for f in flights:
        if (f.config, f.load, f.record) not in keys:
            keys.append((f.config, f.load, f.record))
    rows = [['config', 'load', 'runs', 'cores', 'w/o rec', 'f8 cores', 'f8 w/o rec',
             'RTF', 'lat p50 ms', 'lat p99 ms',
             'lat max ms', 'missed', 'gap p99 ms', 'RMS m']]

    def med(values: list[float]) -> float:
        values = [v for v in values if isinstance(v, float) and not math.isnan(v)]
        return statistics.median(values) if values else NAN

    for config, load, record in keys:
        group = [f for f in flights if (f.config, f.load, f.record) == (config, load, record)
                 and f.ran]
        s = [f.stats for f in group]
        rows.append([config + (' +record' if record else ''), load, str(len(group)),
                     _num(med([f.cores_total for f in group])),
                     _num(med([f.cores_without_recorder for f in group])),
                     _num(med([f.figure8_cores_total for f in group])),
                     _num(med([f.figure8_cores_without_recorder for f in group])),
                     _num(med([x.get('real_time_factor', NAN) for x in s]), 3),
                     *(_num(med([x.get(k, NAN) for x in s]), 1)
                       for k in ('latency_ms.p50', 'latency_ms.p99', 'latency_ms.max')),
                     _num(med([x.get('periods_missed', NAN) for x in s]), 0),
                     _num(med([x.get('actuator_gap_ms_p99', NAN) for x in s]), 1),
                     _num(med([x.get('tracking_rms_m', NAN) for x in s]), 3)])
    return rows


def machine_description() -> dict[str, Any]:
    """CPU model, cores, Python, rclpy version, kernel, date (without importing rclpy)."""
    import importlib.metadata

    model = platform.processor() or 'unknown'
    with contextlib.suppress(OSError):
        for line in Path('/proc/cpuinfo').read_text().splitlines():
            if line.startswith('model name'):
                model = line.split(':', 1)[1].strip()
                break
    try:
        rclpy = importlib.metadata.version('rclpy')
    except importlib.metadata.PackageNotFoundError:
        rclpy = 'unknown'
    try:
        usable = len(os.sched_getaffinity(0))
    except (AttributeError, OSError):
        usable = os.cpu_count() or 0
    commit = ''
    with contextlib.suppress(OSError, subprocess.SubprocessError):
        commit = subprocess.run(['git', '-C', str(_repo()), 'rev-parse', '--short', 'HEAD'],
                                capture_output=True, text=True, timeout=5).stdout.strip()
    return {
        'cpu_model': model, 'cores': os.cpu_count(), 'usable_cores': usable,
        'python': platform.python_version(), 'rclpy': rclpy,
        'rmw': os.environ.get('RMW_IMPLEMENTATION', ''),
        'kernel': f'{platform.system()} {platform.release()}',
        'load_average': [round(x, 2) for x in os.getloadavg()],
        'date': datetime.datetime.now(datetime.UTC).isoformat(timespec='seconds'),
        'commit': commit,
    }


def markdown_report(flights: Sequence[Flight], machine: Mapping[str, Any],
                    command: str = '') -> str:
    """The whole Markdown report: machine, results, cores per process, medians if repeated."""
    lines = ['# vaa bench graph', '']
    if command:
        lines += [f'`{command}`', '']
    lines += [f"- CPU: {machine.get('cpu_model')}, {machine.get('cores')} cores "
              f"({machine.get('usable_cores')} usable)",
              f"- Python {machine.get('python')}, rclpy {machine.get('rclpy')}, "
              f"{machine.get('rmw')}, {machine.get('kernel')}",
              f"- date {machine.get('date')}, commit {machine.get('commit') or 'unknown'}, "
              f"load average at start {machine.get('load_average')}", '',
              '## Flights', '', markdown_table(table_rows(flights)), '',
              '## CPU per process [cores]', '', markdown_table(process_rows(flights)), '',
              '## CPU per process during the figure-eight [cores]', '',
              markdown_table(process_rows(flights, figure8=True)), '']
    if len({(f.config, f.load, f.record) for f in flights}) < len(flights):
        lines += ['## Medians over the repeats', '', markdown_table(summary_rows(flights)), '']
    return '\n'.join(lines)


def _jsonable(value: Any) -> Any:
    if isinstance(value, float) and math.isnan(value):
        return None
    if isinstance(value, dict):
        return {k: _jsonable(v) for k, v in value.items()}
    if isinstance(value, list | tuple):
        return [_jsonable(v) for v in value]
    return value


def json_report(flights: Sequence[Flight], machine: Mapping[str, Any], command: str = ''
                ) -> str:
    """The JSON report (NaN written as null)."""
    return json.dumps(_jsonable({'bench': 'graph', 'command': command, 'machine': dict(machine),
                                 'flights': [asdict(f) for f in flights]}), indent=2) + '\n'


def flight_params(config: str, stats_file: Path) -> dict[str, Any]:
    """The parameter file of one flight: start.sh's scenario, the stats file, the config's."""
    merged: dict[str, Any] = {'sim': {'ros__parameters': {'scenario': SCENARIO,
                                                          'stats_file': str(stats_file)}}}
    for node, section in CONFIG_PARAMS[config].items():
        merged.setdefault(node, {}).setdefault('ros__parameters', {}).update(
            section['ros__parameters'])
    return merged


def parse_configs(text: str) -> list[str]:
    """``default,today`` -> the list; raises ValueError naming an unknown one."""
    names = [c.strip() for c in text.split(',') if c.strip()]
    unknown = [c for c in names if c not in CONFIGS]
    if unknown or not names:
        raise ValueError(f"unknown configuration {', '.join(unknown) or '(none)'}; "
                         f"known: {', '.join(CONFIGS)}")
    return list(dict.fromkeys(names))


# --------------------------------------------------------------------------------------------
# Running flights


def _repo() -> Path:
    env = os.environ.get('VAA_REPO')
    if env:
        return Path(env)
    return Path(__file__).resolve().parents[4]


def _prctl_preexec(sig: int, new_group: bool) -> Any:
    """A preexec_fn: own process group (Ctrl-C reaches only the bench), ``sig`` at our death."""
    try:
        prctl = ctypes.CDLL(None, use_errno=True).prctl if sys.platform.startswith('linux') \
            else None
    except (OSError, AttributeError):
        prctl = None
    parent = os.getpid()

    def setup() -> None:
        if new_group:
            os.setpgid(0, 0)
        for s in (signal.SIGINT, signal.SIGTERM, signal.SIGHUP):
            signal.signal(s, signal.SIG_DFL)
        if prctl is not None:
            prctl(_PR_SET_PDEATHSIG, int(sig), 0, 0, 0)
            if os.getppid() != parent:
                os._exit(1)
    return setup


class BenchInterruptedError(Exception):
    """SIGINT or SIGTERM reached the bench."""


@contextlib.contextmanager
def cpu_hog(active: bool):
    """One busy-looping process while the block runs (killed on any exit)."""
    if not active:
        yield None
        return
    hog = subprocess.Popen(['python3', '-c', 'while True: pass'], stdin=subprocess.DEVNULL,
                           stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL,
                           preexec_fn=_prctl_preexec(signal.SIGKILL, True))
    try:
        yield hog
    finally:
        with contextlib.suppress(ProcessLookupError):
            hog.kill()
        hog.wait()


def _reader(stream: Any, log: Any, lines: queue.Queue) -> None:
    for raw in iter(stream.readline, b''):
        text = raw.decode('utf-8', 'replace').rstrip('\r\n')
        log.write(text + '\n')
        log.flush()
        if text.startswith('[launch]') or figure8_marker(text):
            lines.put(text)
    stream.close()
    lines.put(None)


def _tail(path: Path, n: int = 6) -> str:
    try:
        lines = path.read_text(encoding='utf-8', errors='replace').splitlines()
    except OSError:
        return ''
    return ' | '.join(line.strip() for line in lines[-n:])


def _launch_argv(params: Path, duration: float, config: str, record: Path | None) -> list[str]:
    repo = _repo()
    argv = [sys.executable, str(repo / 'scripts' / 'launch.py'), str(repo / 'graphs' / 'sim.yaml'),
            '--params', str(params), '--script', str(repo / 'flights' / f'{SCENARIO}.txt'),
            '--duration', f'{duration:g}', '--color', 'never', *CONFIG_OPTIONS[config]]
    if record is not None:
        argv += ['--record', str(record)]
    return argv


def _flight_env(config: str, domain: int) -> dict[str, str]:
    env = dict(os.environ)
    env.pop('VAA_EXECUTOR', None)
    env.update(CONFIG_ENV[config])
    env['ROS_DOMAIN_ID'] = str(domain)
    env['PYTHONUNBUFFERED'] = '1'
    env['NO_COLOR'] = '1'
    return env


def _stop_launcher(proc: subprocess.Popen, grace: float) -> None:
    """SIGINT (the launcher lands and stops the graph), then SIGKILL after ``grace`` s."""
    if proc.poll() is not None:
        return
    with contextlib.suppress(ProcessLookupError):
        proc.send_signal(signal.SIGINT)
    try:
        proc.wait(timeout=grace)
    except subprocess.TimeoutExpired:
        with contextlib.suppress(ProcessLookupError):
            proc.kill()             # its nodes die with it (PR_SET_PDEATHSIG)
        proc.wait()


def fly(flight: Flight, directory: Path, domain: int, duration: float, warmup: float) -> Flight:
    """Fly once and fill ``flight`` in; on a signal, stop everything, then raise."""
    if directory.exists():
        shutil.rmtree(directory)
    directory.mkdir(parents=True)
    flight.directory = str(directory)
    flight.speed_probe_s = speed_probe()
    stats_file = directory / 'stats.json'
    params = directory / 'params.yaml'
    params.write_text(yaml.safe_dump(flight_params(flight.config, stats_file)), encoding='utf-8')
    bag = directory / 'bag' if flight.record else None
    argv = _launch_argv(params, duration, flight.config, bag)
    env = _flight_env(flight.config, domain)
    (directory / 'command.txt').write_text(
        ' '.join(f'{k}={v}' for k, v in sorted(CONFIG_ENV[flight.config].items()))
        + f' ROS_DOMAIN_ID={domain} ' + ' '.join(argv) + '\n', encoding='utf-8')

    dry = subprocess.run([*argv, '--dry-run'], env=env, capture_output=True, text=True,
                         timeout=60)
    expected, kept = count_dry_run(dry.stdout)
    if kept:
        shutil.rmtree(kept, ignore_errors=True)
    if dry.returncode != 0 or expected == 0:
        flight.launcher_rc = dry.returncode
        flight.notes.append('launcher refused: ' + (dry.stderr.strip().splitlines() or ['?'])[-1])
        return flight

    log_path = directory / 'launch.log'
    lines: queue.Queue = queue.Queue()
    port = FOXGLOVE_PORT if flight.config == 'foxglove' else None
    with cpu_hog(flight.load == 'hog'), open(log_path, 'w', encoding='utf-8') as log, \
            viewing(port) as viewer:
        proc = subprocess.Popen(argv, env=env, stdin=subprocess.DEVNULL, stdout=subprocess.PIPE,
                                stderr=subprocess.STDOUT,
                                preexec_fn=_prctl_preexec(signal.SIGINT, True))
        reader = threading.Thread(target=_reader, args=(proc.stdout, log, lines), daemon=True)
        reader.start()
        try:
            samples, figure8 = _watch(proc, lines, expected, duration + 60.0, warmup, flight)
            try:
                flight.launcher_rc = proc.wait(timeout=120.0)
            except subprocess.TimeoutExpired:
                flight.notes.append('launcher did not end; stopped by the bench')
                _stop_launcher(proc, 60.0)
                flight.launcher_rc = proc.returncode
        except BaseException:
            _stop_launcher(proc, 60.0)
            raise
        finally:
            reader.join(timeout=5.0)
        if viewer is not None:
            flight.notes.append(f'Foxglove viewer: {sum(viewer.counts.values())} messages on '
                                f'{len(viewer.counts)} topics' + (f' ({viewer.error})'
                                                                  if viewer.error else ''))
    if flight.launcher_rc:
        with contextlib.suppress(OSError):
            for line in log_path.read_text(encoding='utf-8', errors='replace').splitlines():
                why = failure_reason(line)
                if why:
                    flight.notes.append(f'launcher: {why}')
    cores, window = cores_per_name(samples)
    if cores:
        flight.ran = True
        flight.cores = dict(sorted(cores.items()))
        flight.window_s = window
        flight.cores_total, flight.cores_without_recorder = totals(cores)
    else:
        flight.notes.append('no measurement window: ' + _tail(log_path))
    cores, window = cores_per_name(figure8)
    if cores:
        flight.figure8_cores = dict(sorted(cores.items()))
        flight.figure8_window_s = window
        flight.figure8_cores_total, flight.figure8_cores_without_recorder = totals(cores)
    elif flight.ran:
        flight.notes.append('no figure-eight window (its FSM lines were not seen)')
    stats, notes = read_stats(stats_file)
    flight.stats = stats
    flight.notes += notes
    want = CONFIG_MODE[flight.config]
    if stats.get('mode') and stats['mode'] != want:
        flight.notes.append(f"sim mode {stats['mode']}, expected {want}")
    if bag is not None and bag.exists():
        size = sum(p.stat().st_size for p in bag.rglob('*') if p.is_file())
        flight.notes.append(f'bag {size / 1e6:.0f} MB (deleted)')
        shutil.rmtree(bag, ignore_errors=True)
    return flight


def _watch(proc: subprocess.Popen, lines: queue.Queue, expected: int, limit: float,
           warmup: float, flight: Flight) -> tuple[list[Sample], list[Sample]]:
    """Follow the launcher's lines and sample the CPU of its processes.

    Returns the samples of the whole window and those of the figure-eight.
    """
    tracked: dict[int, str] = {proc.pid: LAUNCHER}
    marks: dict[str, int] = {}
    started = 0
    stopping = False
    begin_at: float | None = None
    samples: list[Sample] = []
    deadline = time.monotonic() + limit
    while True:
        eof = False
        while True:
            try:
                line = lines.get_nowait()
            except queue.Empty:
                break
            if line is None:
                eof = True
                break
            hit = parse_started(line)
            if hit is not None:
                name, pid = hit
                tracked[pid] = name
                started += 1
            elif is_stopping(line):
                stopping = True
            else:
                mark = figure8_marker(line)
                if mark is not None and mark not in marks:
                    marks[mark] = len(samples)
        if begin_at is None and started >= expected and not stopping:
            begin_at = time.monotonic() + warmup
        if stopping or eof or proc.poll() is not None:
            break
        if time.monotonic() > deadline:
            flight.notes.append(f'no end after {limit:.0f} s; stopped by the bench')
            break
        if begin_at is not None and time.monotonic() >= begin_at:
            sample, complete = take_sample(tracked)
            if not complete:
                break                      # the last sample in which all were alive
            samples.append(sample)
        time.sleep(SAMPLE_PERIOD if begin_at is not None else 0.05)
    return samples, phase_samples(samples, marks.get('start'), marks.get('end'))


def _raise_interrupted(signum: int, frame: Any) -> None:
    raise BenchInterruptedError(signal.Signals(signum).name)


def _plan(configs: Sequence[str], loads: Sequence[str], repeat: int, record: bool
          ) -> list[Flight]:
    """The flights in flying order.

    With ``record``, each of the ``repeat`` default flights under the first
    load is followed at once by its recorded twin (the machine's speed drifts:
    a pair flown back to back is the fair comparison); without the default
    configuration in ``configs``, the recorded flights come last.
    """
    flights = []

    def recorded(i: int) -> Flight:
        label = f'default-{loads[0]}-record' + (f'-{i}' if repeat > 1 else '')
        return Flight(label, 'default', loads[0], i, True)
    for config in configs:
        for load in loads:
            for i in range(1, repeat + 1):
                label = f'{config}-{load}' + (f'-{i}' if repeat > 1 else '')
                flights.append(Flight(label, config, load, i))
                if record and config == 'default' and load == loads[0]:
                    flights.append(recorded(i))
    if record and 'default' not in configs:
        flights += [recorded(i) for i in range(1, repeat + 1)]
    return flights


def run(args: argparse.Namespace) -> int:
    """Fly the flights one after another; print and write the results."""
    try:
        configs = parse_configs(args.configs)
    except ValueError as error:
        print(f'vaa bench graph: error: --configs: {error}', file=sys.stderr)
        return 2
    if args.repeat < 1 or not args.duration > 0 or args.warmup < 0 or \
            not 0 <= args.domain <= 232:
        print('vaa bench graph: error: --repeat >= 1, --duration > 0, --warmup >= 0, '
              '--domain 0-232', file=sys.stderr)
        return 2
    out = Path(args.out)
    if out.exists() and not out.is_dir():
        print(f'vaa bench graph: error: --out {out} is not a directory', file=sys.stderr)
        return 2
    loads = {'both': ['idle', 'hog'], 'idle': ['idle'], 'hog': ['hog']}[args.hog]
    flights = _plan(configs, loads, args.repeat, args.record)
    command = 'vaa bench graph ' + ' '.join(sys.argv[3:] if sys.argv[1:3] == ['bench', 'graph']
                                            else sys.argv[1:])
    machine = machine_description()
    out.mkdir(parents=True, exist_ok=True)
    print(f"vaa bench graph: {len(flights)} flights of {SCENARIO} (about 25-40 s each, at most "
          f"{args.duration:g} s), ROS_DOMAIN_ID {args.domain}, results in {out}/\n"
          f"  {machine['cpu_model']}, {machine['cores']} cores, Python {machine['python']}, "
          f"rclpy {machine['rclpy']}, load average {machine['load_average']}", flush=True)
    old = {s: signal.signal(s, _raise_interrupted) for s in (signal.SIGINT, signal.SIGTERM)}
    done: list[Flight] = []
    code = 0
    try:
        for flight in flights:
            print(f'  flying {flight.label} ...', flush=True)
            fly(flight, out / 'flights' / flight.label, args.domain, args.duration, args.warmup)
            done.append(flight)
            if not flight.ran:
                code = 1
            if len(done) == 1:
                print(compact_line(table_rows([])[0]), flush=True)
            print(compact_line(table_rows([flight])[1]), flush=True)
            print('    cores: ' + (', '.join(f'{n} {c:.2f}' for n, c in flight.cores.items())
                                   or 'n/a'), flush=True)
    except BenchInterruptedError as why:
        print(f'vaa bench graph: {why}: stopped; the flights so far are written', file=sys.stderr)
        code = 130
    finally:
        for s, handler in old.items():
            signal.signal(s, handler)
        if done:
            (out / 'graph-bench.json').write_text(json_report(done, machine, command),
                                                  encoding='utf-8')
            report = markdown_report(done, machine, command)
            (out / 'graph-bench.md').write_text(report, encoding='utf-8')
    if done:
        print()
        print(report)
        print(f'written: {out / "graph-bench.json"}, {out / "graph-bench.md"}')
    return code


EPILOG = """\
example:
  vaa bench graph                                # 6 flights: 3 configurations x idle/hog
  vaa bench graph --configs today --no-hog       # one flight
  vaa bench graph --configs default --repeat 3 --record --out /tmp/bench

exit codes: 0 every flight ran (even unsafe ones), 1 a flight could not run,
2 bad usage, 130 interrupted (the flights so far are written).
"""


def add_parser(targets: argparse._SubParsersAction) -> None:
    """Register the ``graph`` target of ``vaa bench``."""
    p = targets.add_parser(
        'graph', help='the live simulation graph (figure8, headless): CPU per process, '
                      'latency, real-time factor per configuration',
        description=__doc__, epilog=EPILOG,
        formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument('--configs', default=','.join(DEFAULT_CONFIGS), metavar='LIST',
                   help=f"comma-separated configurations of {', '.join(CONFIGS)} (default "
                        f"{','.join(DEFAULT_CONFIGS)})")
    load = p.add_mutually_exclusive_group()
    load.add_argument('--hog', dest='hog', action='store_const', const='hog', default='both',
                      help='fly only with one CPU hog (default: idle and with a hog)')
    load.add_argument('--no-hog', dest='hog', action='store_const', const='idle',
                      help='fly only idle')
    p.add_argument('--repeat', type=int, default=1, metavar='N',
                   help='flights per configuration and load (default 1)')
    p.add_argument('--record', action='store_true',
                   help='also fly each default flight of the first load again, right '
                        'after it, with the recorder (launcher --record; the bag is '
                        'deleted after measuring)')
    p.add_argument('--domain', type=int, default=77, metavar='ID',
                   help='ROS_DOMAIN_ID of the flights (default 77)')
    p.add_argument('--out', default='bench-graph', metavar='DIR',
                   help='where graph-bench.json, graph-bench.md and flights/ go '
                        '(default ./bench-graph/)')
    p.add_argument('--duration', type=float, default=90.0, metavar='S',
                   help="the launcher's --duration: the longest a flight may take "
                        '(default 90 s; the FSM quits after landing, about 25-40 s)')
    p.add_argument('--warmup', type=float, default=0.0, metavar='S',
                   help='start the CPU window S seconds after every process started '
                        '(default 0: the start-up of the processes is counted)')
    p.set_defaults(func=run)
