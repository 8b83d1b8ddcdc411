"""The project rule for every live test that flies the vehicle: it fails past 30 deg of true tilt.

One shared way, whatever else the test checks:

* the simulator writes the referee's figures to its ``stats_file`` at exit
  (vaa_sim/sim_node.py; the sim's own limit for "unsafe" is 60 deg, ours is
  stricter). A test that starts ``vaa_sim.sim_node`` itself passes
  :func:`sim_param` (``-p stats_file:=...``); one that starts the graph with
  ``scripts/start.sh`` or ``scripts/launch.py`` passes :func:`params_file` as
  ``--params``. After the sim has stopped, :func:`assert_upright` reads the
  file and asserts the worst true tilt;
* a test that records a bag can instead score /sim/truth in the bag with the
  independent ``rosbags`` reader (:func:`assert_bag_upright`), as
  ``../shared/tools/flight_check.py`` does.

Both fail with a message naming the worst tilt and when it happened
(simulated time).
"""

from __future__ import annotations

import json
import math
import re
from pathlib import Path

import yaml

#: [deg] the worst true tilt a live test flight may reach (project rule)
MAX_TILT_DEG = 30.0


#: The most simulated seconds per wall-clock second a live flight test gives the lockstep
#: simulator. In lockstep every control period waits for the flight stack's command and every
#: other node runs on the sim's /clock, so the flight in simulated time is the same at any
#: speed; a busy machine only makes it slower (docs/SIMULATOR.md, "Lockstep and real time").
#: Tests that measure wall-clock rates, or that fly on the wall clock, keep 1.
TEST_REAL_TIME_FACTOR = 3.0
#: The ``-p`` argument of a directly started sim node for that speed.
FAST_SIM = f'real_time_factor:={TEST_REAL_TIME_FACTOR}'


def sim_param(stats: Path) -> str:
    """The ``-p`` argument that makes a directly started sim node write ``stats``."""
    return f'stats_file:={stats}'


def params_file(directory: Path, stats: Path, extra: dict | None = None) -> Path:
    """A ``--params`` file for start.sh / launch.py: the sim writes ``stats``; ``extra`` merged.

    ``extra`` is ``{node_name: {parameter: value}}``.
    """
    sections: dict = {'sim': {'ros__parameters': {'stats_file': str(stats)}}}
    for node, values in (extra or {}).items():
        sections.setdefault(node, {'ros__parameters': {}})['ros__parameters'].update(values)
    path = Path(directory) / 'flight_safety_params.yaml'
    path.write_text(yaml.safe_dump(sections), encoding='utf-8')
    return path


def read_stats(stats: Path, log: str = '') -> dict:
    """The sim's stats JSON; fails when the sim did not write it (it did not exit cleanly)."""
    path = Path(stats)
    assert path.is_file(), (f'the sim wrote no stats file {path} (it did not reach its exit '
                            f'report: killed, or never started); its log ends: {log[-2000:]}')
    return json.loads(path.read_text(encoding='utf-8'))


def assert_upright(stats: Path, log: str = '', limit_deg: float = MAX_TILT_DEG) -> dict:
    """Assert the flight in the sim's ``stats`` file never tilted ``limit_deg`` or more."""
    figures = read_stats(stats, log)
    tilt = float(figures['worst_tilt_deg'])
    verdict = str(figures.get('verdict', ''))
    at = re.search(r'worst true tilt [0-9.]+ deg at ([0-9.]+) s', verdict)
    when = f'at {at.group(1)} s of simulated time' if at else 'at an unknown time'
    assert math.isfinite(tilt) and tilt < limit_deg, (
        f'the vehicle tilted {tilt:.1f} deg {when} (limit {limit_deg:g} deg); '
        f'sim referee: {verdict}; sim {figures.get("sim_time", math.nan):.1f} s in '
        f'{figures.get("wall_time", math.nan):.1f} s wall, '
        f'{figures.get("lockstep_timeouts")} lockstep timeouts')
    return figures


def bag_tilt(bag: Path) -> tuple[float, float, int]:
    """(worst true tilt [deg], its time [s] from the first truth, truth samples) of a bag."""
    from rosbags.highlevel import AnyReader

    worst, worst_t, first, count = -1.0, math.nan, None, 0
    with AnyReader([Path(bag)]) as reader:
        conns = [c for c in reader.connections if c.topic == '/sim/truth']
        for conn, _, raw in reader.messages(connections=conns):
            msg = reader.deserialize(raw, conn.msgtype)
            t = msg.header.stamp.sec + msg.header.stamp.nanosec * 1e-9   # simulated time
            first = t if first is None else first
            q = msg.attitude
            tilt = math.degrees(math.acos(max(-1.0, min(1.0, 1.0 - 2.0 * (q.x * q.x
                                                                         + q.y * q.y)))))
            if not math.isfinite(tilt):
                tilt = 180.0                   # a NaN attitude is no upright flight
            if tilt > worst:
                worst, worst_t = tilt, t - first
            count += 1
    return worst, worst_t, count


def assert_bag_upright(bag: Path, limit_deg: float = MAX_TILT_DEG) -> float:
    """Assert /sim/truth in ``bag`` never tilted ``limit_deg`` or more; the worst tilt [deg]."""
    worst, at, count = bag_tilt(bag)
    assert count > 0, f'no /sim/truth in the bag {bag}'
    assert worst < limit_deg, (f'the vehicle tilted {worst:.1f} deg at {at:.1f} s of simulated '
                               f'time from the first truth sample (limit {limit_deg:g} deg; '
                               f'{count} truth samples in {bag})')
    return worst
