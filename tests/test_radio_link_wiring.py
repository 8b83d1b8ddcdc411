"""The real radio_link node between a ground-station publisher and a vehicle listener.

Three processes on a private DDS domain: radio_link (with its shipped
config/radio_link.yaml), tests/nodes/radio_talker.py (100 Hz mocap, setpoints,
commands, estimator states for 6 s) and tests/nodes/radio_listener.py (records
what comes out). The run happens once per module; each test checks one claim.
"""

from __future__ import annotations

import json
import os
import random
import signal
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from vaa_msgs.msg import TrajectorySetpoint, VehicleCommand

REPO = Path(__file__).resolve().parents[1]
NODES = Path(__file__).parent / 'nodes'
CONFIG = REPO / 'ros2_ws' / 'src' / 'vaa_sim' / 'config' / 'radio_link.yaml'
DURATION_S = 6.0
EDGE_S = 1.5  # left out at both ends of the run when measuring rates


def stop(proc: subprocess.Popen) -> None:
    """SIGINT, then kill if it does not exit within 10 s."""
    if proc.poll() is None:
        proc.send_signal(signal.SIGINT)
        try:
            proc.wait(timeout=10)
        except subprocess.TimeoutExpired:
            proc.kill()
            proc.wait()


def middle(mocap: list[list[float]]) -> tuple[float, float]:
    """The run's middle: from EDGE_S after the first delivered pose to EDGE_S before the last."""
    return mocap[0][0] + EDGE_S, mocap[-1][0] - EDGE_S


def middle_rate(times: list[float], window: tuple[float, float]) -> float:
    """Rate (Hz) of the events inside ``window`` (s, s)."""
    t, (lo, hi) = np.asarray(times), window
    return np.count_nonzero((t >= lo) & (t < hi)) / (hi - lo)


@pytest.fixture(scope='module')
def run() -> dict:
    env = dict(os.environ, PYTHONUNBUFFERED='1',
               ROS_DOMAIN_ID=str(random.SystemRandom().randint(100, 199)))
    procs: list[subprocess.Popen] = []

    def start(*cmd: str) -> subprocess.Popen:
        proc = subprocess.Popen(cmd, env=env, stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                                text=True)
        procs.append(proc)
        return proc

    try:
        link = start(sys.executable, '-m', 'vaa_sim.radio_link_node', '--ros-args',
                     '--params-file', str(CONFIG), '-p', 'seed:=7')
        listener = start(sys.executable, str(NODES / 'radio_listener.py'), '--timeout', '40')
        talker = start(sys.executable, str(NODES / 'radio_talker.py'),
                       '--duration', str(DURATION_S))
        talker_out, talker_err = talker.communicate(timeout=40)
        assert talker.returncode == 0, f'talker failed: {talker_err}'
        listener_out, listener_err = listener.communicate(timeout=20)
        assert listener.returncode == 0, f'listener got no pose: {listener_err}'
        stop(link)
        link_out, link_err = link.communicate(timeout=10)
        return {
            'talker': json.loads(talker_out.strip().splitlines()[-1]),
            'listener': json.loads(listener_out.strip().splitlines()[-1]),
            'link_returncode': link.returncode, 'link_log': link_err,
        }
    finally:
        for proc in procs:
            stop(proc)


def test_a_100_hz_mocap_stream_comes_out_at_40_hz_within_5_percent(run):
    mocap = run['listener']['mocap']
    rate = middle_rate([m[0] for m in mocap], middle(mocap))
    print(f'delivered mocap rate over the middle of the run: {rate:.2f} Hz')
    assert rate == pytest.approx(40.0, rel=0.05)


def test_the_talker_really_published_at_100_hz(run):
    published = len(run['talker']['mocap_stamps'])
    assert published / DURATION_S == pytest.approx(100.0, rel=0.05)


def test_forwarded_poses_keep_the_publisher_stamps_and_their_order(run):
    published = {seq: (sec, nsec) for seq, sec, nsec in run['talker']['mocap_stamps']}
    received = run['listener']['mocap']
    assert len(received) > 100
    for _, seq, sec, nsec in received:
        assert published[int(seq)] == (sec, nsec), f'pose {seq} was restamped'
    seqs = [int(m[1]) for m in received]
    assert seqs == sorted(seqs) and len(set(seqs)) == len(seqs)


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
    rate = middle_rate(listener['state_times'], middle(listener['mocap']))
    assert rate == pytest.approx(10.0, rel=0.1)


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
    assert run['link_returncode'] == 0, run['link_log']
