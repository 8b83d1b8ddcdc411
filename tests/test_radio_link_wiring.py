"""The real radio_link node between a ground-station publisher and a vehicle listener.

Wall-clock run, three processes on a private DDS domain: radio_link (with its
shipped config/radio_link.yaml), tests/nodes/radio_talker.py (100 Hz mocap,
setpoints, commands, estimator states, 20 Hz controller status for 6 s) and
tests/nodes/radio_listener.py (records what comes out). Simulated-time run:
radio_link with use_sim_time and a link-down window, driven by
tests/nodes/radio_sim_clock.py at twice real time.
Each run happens once per module; each test checks one claim.
"""

from __future__ import annotations

import json
import subprocess
import sys
from collections.abc import Iterator
from pathlib import Path

import numpy as np
import pytest
from domains import node_env, private_domain
from processes import stop

from vaa_msgs.msg import ControllerStatus, TrajectorySetpoint, VehicleCommand

REPO = Path(__file__).resolve().parents[1]
NODES = Path(__file__).parent / 'nodes'
CONFIG = REPO / 'ros2_ws' / 'src' / 'vaa_sim' / 'config' / 'radio_link.yaml'
RADIO_LINK = (sys.executable, '-m', 'vaa_sim.radio_link_node', '--ros-args',
              '--params-file', str(CONFIG))
DURATION_S = 6.0
EDGE_S = 1.5  # left out at both ends of the wall-clock run when measuring rates
SIM_START_S = 100.0  # radio_sim_clock.py starts /clock here
SIM_WINDOW_S = (1.5, 2.5)  # link down, in seconds since radio_link's first clock reading


class Processes:
    """Node processes on one private DDS domain, all stopped by ``stop_all``."""

    def __init__(self, domain: int) -> None:
        self.env = node_env(domain)
        self.procs: list[subprocess.Popen] = []

    def start(self, *cmd: str) -> subprocess.Popen:
        proc = subprocess.Popen(cmd, env=self.env, stdout=subprocess.PIPE,
                                stderr=subprocess.PIPE, text=True)
        self.procs.append(proc)
        return proc

    @staticmethod
    def stop(proc: subprocess.Popen) -> None:
        stop(proc)

    def stop_all(self) -> None:
        for proc in self.procs:
            stop(proc)
            for stream in (proc.stdout, proc.stderr):
                if stream:
                    stream.close()


def last_json(proc: subprocess.Popen, timeout: float, what: str) -> dict:
    out, err = proc.communicate(timeout=timeout)
    assert proc.returncode == 0, f'{what} failed ({proc.returncode}): {err}'
    return json.loads(out.strip().splitlines()[-1])


def stop_link(procs: Processes, link: subprocess.Popen) -> dict:
    procs.stop(link)
    _, err = link.communicate(timeout=10)
    return {'returncode': link.returncode, 'log': err}


@pytest.fixture(scope='module')
def run() -> Iterator[dict]:
    with private_domain() as domain:
        yield from _run(Processes(domain))


def _run(procs: Processes) -> Iterator[dict]:
    try:
        link = procs.start(*RADIO_LINK, '-p', 'seed:=7')
        listener = procs.start(sys.executable, str(NODES / 'radio_listener.py'),
                               '--timeout', '40')
        talker = procs.start(sys.executable, str(NODES / 'radio_talker.py'),
                             '--duration', str(DURATION_S))
        talker_record = last_json(talker, 40, 'talker')
        listener_record = last_json(listener, 20, 'listener (no pose arrived?)')
        yield {'talker': talker_record, 'listener': listener_record,
               'link': stop_link(procs, link)}
    finally:
        procs.stop_all()


@pytest.fixture(scope='module')
def sim_run() -> Iterator[dict]:
    with private_domain() as domain:
        yield from _sim_run(Processes(domain))


def _sim_run(procs: Processes) -> Iterator[dict]:
    start, end = SIM_WINDOW_S
    try:
        link = procs.start(*RADIO_LINK, '-p', 'use_sim_time:=true',
                           '-p', f'link_down_windows:=[{start}, {end}]')
        driver = procs.start(sys.executable, str(NODES / 'radio_sim_clock.py'),
                             '--duration', '4.0', '--speed', '2.0')
        record = last_json(driver, 40, 'radio_sim_clock')
        yield {**record, 'link': stop_link(procs, link)}
    finally:
        procs.stop_all()


def middle(mocap: list[list[float]]) -> tuple[float, float]:
    """The run's middle: from EDGE_S after the first delivered pose to EDGE_S before the last."""
    return mocap[0][0] + EDGE_S, mocap[-1][0] - EDGE_S


def rate_in(times: list[float], window: tuple[float, float]) -> float:
    """Rate (Hz) of the events inside ``window`` (s, s)."""
    t, (lo, hi) = np.asarray(times), window
    return np.count_nonzero((t >= lo) & (t < hi)) / (hi - lo)


# ---- wall clock ----------------------------------------------------------------------------

def test_a_100_hz_mocap_stream_comes_out_at_40_hz_within_5_percent(run):
    mocap = run['listener']['mocap']
    rate = rate_in([m[0] for m in mocap], middle(mocap))
    print(f'delivered mocap rate over the middle of the run: {rate:.2f} Hz')
    assert rate == pytest.approx(40.0, rel=0.05)


def test_the_talker_really_published_at_100_hz(run):
    published = len(run['talker']['mocap_stamps'])
    assert published / DURATION_S == pytest.approx(100.0, rel=0.05)


def test_forwarded_poses_keep_the_publisher_stamps_and_their_order(run):
    published = {seq: (sec, nsec) for seq, sec, nsec in run['talker']['mocap_stamps']}
    received = run['listener']['mocap']
    assert len(received) > 100
    for _, seq, sec, nsec, _ in received:
        assert published[int(seq)] == (sec, nsec), f'pose {seq} was restamped'
    seqs = [int(m[1]) for m in received]
    assert seqs == sorted(seqs) and len(set(seqs)) == len(seqs)


def test_poses_arrive_about_the_configured_10_ms_after_their_stamp(run):
    mocap = run['listener']['mocap']
    lo, hi = middle(mocap)
    delays = np.array([(m[4] - (m[2] * 10**9 + m[3])) * 1e-9
                       for m in mocap if lo <= m[0] < hi])
    print(f'stamp-to-arrival delay: median {np.median(delays) * 1e3:.2f} ms, '
          f'min {delays.min() * 1e3:.2f} ms, max {delays.max() * 1e3:.2f} ms')
    assert delays.min() >= 0.008                     # latency - jitter
    assert 0.009 <= np.median(delays) <= 0.015       # 10 ms + two DDS hops
    assert np.percentile(delays, 95) < 0.025


def test_a_setpoint_reaches_the_vehicle_with_its_content(run):
    setpoint = run['listener']['setpoint']
    assert setpoint['count'] >= 0.8 * run['talker']['setpoint']
    assert setpoint['frame_id'] == 'ned'
    assert setpoint['mode'] == TrajectorySetpoint.MODE_VELOCITY
    assert setpoint['frame'] == TrajectorySetpoint.FRAME_HEADING
    assert setpoint['velocity'] == pytest.approx([1.5, -0.25, 0.125])
    assert setpoint['yaw_mode'] == TrajectorySetpoint.YAW_RATE
    assert setpoint['yaw_rate'] == pytest.approx(0.3)


def test_a_command_reaches_the_vehicle(run):
    assert run['listener']['command'] == {
        'command': VehicleCommand.ARM, 'source': 'radio_wiring_test'}


def test_estimator_telemetry_reaches_the_ground_capped_at_10_hz(run):
    listener = run['listener']
    rate = rate_in(listener['state_times'], middle(listener['mocap']))
    assert rate == pytest.approx(10.0, rel=0.1)


def test_the_controller_status_reaches_the_ground_in_order_capped_at_10_hz(run):
    listener = run['listener']
    received = listener['control_status']
    rate = rate_in([r[0] for r in received], middle(listener['mocap']))
    assert rate == pytest.approx(10.0, rel=0.1)          # the controller's 20 Hz, halved
    assert run['talker']['status'] / DURATION_S == pytest.approx(20.0, rel=0.05)
    seqs = [r[1] for r in received]
    assert seqs == sorted(seqs) and len(set(seqs)) == len(seqs)
    assert all(r[2] is True and r[3] == ControllerStatus.MODE_AUTO_POSITION for r in received)


def test_the_link_status_reports_the_cap_and_the_latency_once_a_second(run):
    listener = run['listener']
    lo, hi = middle(listener['mocap'])
    statuses = [s for s in listener['statuses'] if lo <= s['time'] <= hi]
    assert len(statuses) >= 2
    assert np.diff([s['time'] for s in statuses]) == pytest.approx(1.0, abs=0.1)
    for status in statuses:
        assert status['link_up'] is True
        assert status['mocap_rate'] == pytest.approx(40.0, abs=2.0)
        assert status['mean_latency'] == pytest.approx(0.010, abs=0.002)
        assert status['dropped_rate_cap'] > 0 and status['forwarded'] > 0
        assert status['dropped_loss'] == status['dropped_link_down'] == 0


def test_the_node_exits_cleanly_on_sigint(run):
    assert run['link']['returncode'] == 0, run['link']['log']


# ---- simulated time ------------------------------------------------------------------------

def test_on_sim_time_the_cap_holds_40_hz_of_simulated_time(sim_run):
    stamps = sim_run['received']
    before = rate_in(stamps, (SIM_START_S + 0.3, SIM_START_S + 1.3))
    after = rate_in(stamps, (SIM_START_S + 2.8, SIM_START_S + 3.8))
    print(f'sim time: {before:.1f} Hz before and {after:.1f} Hz after the outage, '
          f'{sim_run["wall_s"]:.2f} s wall for 4 s simulated')
    assert before == pytest.approx(40.0, abs=2.0)
    assert after == pytest.approx(40.0, abs=2.0)   # on the wall clock it would read 20 Hz


def test_on_sim_time_the_link_down_window_counts_from_the_first_clock_reading(sim_run):
    stamps = np.asarray(sim_run['received'])
    start, end = SIM_START_S + SIM_WINDOW_S[0], SIM_START_S + SIM_WINDOW_S[1]
    assert not np.any((stamps > start + 0.05) & (stamps < end - 0.05))
    down = [s for s in sim_run['statuses'] if not s['link_up']]
    assert down and all(start <= s['stamp'] <= end + 0.05 for s in down)
    assert sim_run['statuses'][-1]['dropped_link_down'] == pytest.approx(100, abs=5)


def test_on_sim_time_the_node_exits_cleanly_on_sigint(sim_run):
    assert sim_run['link']['returncode'] == 0, sim_run['link']['log']
