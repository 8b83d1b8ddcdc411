"""mc_quat_pos_control turns the simulated Vicon, through the radio, into 40 Hz NED velocity.

Real processes on a private DDS domain (``ros_env``). Mocap run: the sim node
(hover scenario: the vehicle sits landed at the origin), the radio_link node
(100 Hz Vicon in, 40 Hz out), mc_quat_pos_control with its shipped config,
and tests/nodes/mocap_velocity_probe.py, which records /uav/velocity/measured,
the /uav/mocap/pose stamps and /sim/truth for 6 s. GPS run: the node with
``use_gps:=true`` and tests/nodes/mocap_gps_talker.py, which sends good, NaN
and too-fast GPS velocities and records what comes out. Each run happens once
per module (on its first use; every process is stopped before it returns,
even on failure); each test checks one claim.
"""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from processes import stop

from vaa_msgs.msg import VelocityMeasurement

REPO = Path(__file__).resolve().parents[1]
NODES = Path(__file__).parent / 'nodes'
CONFIG = REPO / 'ros2_ws' / 'src' / 'vaa_estimator' / 'config' / 'mc_quat_pos_control.yaml'
RADIO_CONFIG = REPO / 'ros2_ws' / 'src' / 'vaa_sim' / 'config' / 'radio_link.yaml'
DURATION_S = 6.0

_RUNS: dict[str, dict] = {}


def start(env: dict[str, str], *cmd: str) -> subprocess.Popen:
    return subprocess.Popen(cmd, env=env, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE,
                            text=True)


def record_run(env: dict[str, str]) -> dict:
    """Start the chain, record with the probe, stop everything; the probe's JSON + exit codes."""
    procs: list[subprocess.Popen] = []
    try:
        node = start(env, sys.executable, '-m', 'vaa_estimator.mc_quat_pos_control_node',
                     '--ros-args', '--params-file', str(CONFIG))
        procs.append(node)
        procs.append(start(env, sys.executable, '-m', 'vaa_sim.radio_link_node',
                           '--ros-args', '--params-file', str(RADIO_CONFIG)))
        procs.append(start(env, sys.executable, '-m', 'vaa_sim.sim_node', '--ros-args',
                           '-p', 'scenario:=hover', '-p', 'seed:=5'))
        probe = subprocess.run(
            [sys.executable, str(NODES / 'mocap_velocity_probe.py'), '--duration',
             str(DURATION_S), '--warmup', '1.0', '--timeout', '10'],
            env=env, capture_output=True, text=True, timeout=30, check=False)
        alive = node.poll() is None
        stop(node)
        node_log = node.communicate(timeout=10)[1]
        assert alive, f'mc_quat_pos_control died: {node_log}'
        assert probe.returncode == 0, f'probe failed: {probe.stderr}\nnode log: {node_log}'
        record = json.loads(probe.stdout.strip().splitlines()[-1])
        return {**record, 'node_returncode': node.returncode, 'node_log': node_log}
    finally:
        for proc in procs:
            stop(proc)
            if proc.stderr:
                proc.stderr.close()


def record_gps_run(env: dict[str, str]) -> dict:
    """The node with use_gps and the GPS talker; the talker's JSON + the node's exit code."""
    node = start(env, sys.executable, '-m', 'vaa_estimator.mc_quat_pos_control_node',
                 '--ros-args', '--params-file', str(CONFIG), '-p', 'use_gps:=true')
    try:
        talker = subprocess.run([sys.executable, str(NODES / 'mocap_gps_talker.py')], env=env,
                                capture_output=True, text=True, timeout=30, check=False)
        stop(node)
        node_log = node.communicate(timeout=10)[1]
        assert talker.returncode == 0, f'talker failed: {talker.stderr}\nnode log: {node_log}'
        record = json.loads(talker.stdout.strip().splitlines()[-1])
        return {**record, 'node_returncode': node.returncode, 'node_log': node_log}
    finally:
        stop(node)
        if node.stderr:
            node.stderr.close()


def cached(name: str, recorder, env: dict[str, str]) -> dict:
    """The run ``name``, recorded on its first use in this module."""
    if name not in _RUNS:
        try:
            _RUNS[name] = recorder(env)
        except Exception as error:  # every later test of the run reports the same failure
            _RUNS[name] = {'error': f'{type(error).__name__}: {error}'}
    if 'error' in _RUNS[name]:
        pytest.fail(_RUNS[name]['error'])
    return _RUNS[name]


@pytest.fixture
def run(ros_env) -> dict:
    return cached('mocap', record_run, ros_env)


@pytest.fixture
def gps_run(ros_env) -> dict:
    return cached('gps', record_gps_run, ros_env)


def stamps_s(run: dict) -> np.ndarray:
    return np.array([m['stamp_ns'] for m in run['measurements']]) * 1e-9


def test_the_velocity_measurement_comes_at_the_radios_40_hz_within_5_percent(run):
    t = stamps_s(run)
    assert t.size > 100
    rate = (t.size - 1) / (t[-1] - t[0])
    print(f'{t.size} measurements, {rate:.2f} Hz')
    assert rate == pytest.approx(40.0, rel=0.05)


def test_each_measurement_carries_the_stamp_of_a_forwarded_pose_in_strictly_increasing_order(
        run):
    stamps = [m['stamp_ns'] for m in run['measurements']]
    poses = {stamp for stamp, _ in run['poses']}
    missing = [s for s in stamps if s not in poses]
    assert missing == [], f'{len(missing)} of {len(stamps)} stamps are no mocap capture stamp'
    assert all(b > a for a, b in zip(stamps, stamps[1:], strict=False))


def test_the_measurements_are_ned_mocap_world_velocity_with_position_and_attitude(run):
    for m in run['measurements']:
        assert m['frame_id'] == 'ned'
        assert m['source'] == VelocityMeasurement.SOURCE_MOCAP
        assert m['world_valid'] and m['position_valid'] and m['attitude_valid']
        assert not m['body_valid']
        assert m['rejected'] == 0


def test_the_landed_vehicle_measures_about_zero_velocity_with_the_reported_noise(run):
    v = np.array([m['velocity'] for m in run['measurements']])
    std = np.array([m['velocity_std'] for m in run['measurements']])
    speed = np.linalg.norm(v, axis=1)
    z = v / std[:, None]          # per-axis error in units of the reported velocity_std
    print(f'|v| median {np.median(speed) * 1e3:.1f} mm/s, max {speed.max() * 1e3:.1f} mm/s; '
          f'velocity_std {std.min() * 1e3:.1f}-{std.max() * 1e3:.1f} mm/s; '
          f'scatter / velocity_std {z.std(axis=0)}, max {np.abs(z).max():.1f}')
    assert np.median(speed) < 0.05
    assert np.linalg.norm(v.mean(axis=0)) < 0.005
    # 0.5 mm Vicon noise differenced over the radio's 20/30 ms spacing: 11.5 mm/s
    # (mocap_velocity's docstring), and the reported velocity_std says so sample by sample
    # (the z-scores below). A delivery gap on a busy machine (160 ms seen with a CPU hog)
    # rightly gives a smaller std for that sample, so the nominal figure is the median.
    assert np.median(std) == pytest.approx(0.0115, rel=0.3)
    assert np.all((std > 0.0) & (std < 0.05))
    assert z.std(axis=0) == pytest.approx([1.0] * 3, abs=0.2)
    assert np.abs(z).max() < 5.5


def test_the_measured_position_and_attitude_are_the_true_ones_in_ned(run):
    truth = run['truth']
    assert truth, 'no /sim/truth received'
    p = np.array([m['position'] for m in run['measurements']])
    q = np.array([m['attitude'] for m in run['measurements']])
    q_true = np.array(truth['attitude'])
    angle = 2 * np.arccos(np.clip(np.abs(q @ q_true), 0.0, 1.0))
    assert np.all(q[:, 0] >= 0.0)
    assert np.median(angle) < 0.005          # 0.002 rad per axis of Vicon noise
    assert np.median(p, axis=0) == pytest.approx(truth['position'], abs=0.001)


def test_a_measurement_arrives_well_within_one_mocap_period_of_its_pose(run):
    pose_arrival = dict(run['poses'])
    delays = np.array([(m['arrival_ns'] - pose_arrival[m['stamp_ns']]) * 1e-9
                       for m in run['measurements'] if m['stamp_ns'] in pose_arrival])
    capture = np.array([(m['arrival_ns'] - m['stamp_ns']) * 1e-9 for m in run['measurements']])
    print(f'pose-to-measurement delay: median {np.median(delays) * 1e3:.2f} ms, max '
          f'{delays.max() * 1e3:.2f} ms; capture-to-measurement median '
          f'{np.median(capture) * 1e3:.1f} ms')
    assert delays.size > 100
    assert np.median(delays) < 0.010            # about 1 ms on an idle 2-core machine
    assert np.percentile(delays, 95) < 0.025    # the 40 Hz period


def test_the_node_exits_cleanly_on_sigint(run):
    assert run['node_returncode'] == 0, run['node_log']


# ---- GPS ----------------------------------------------------------------------------------

def test_with_use_gps_every_good_gps_velocity_passes_through_in_ned_as_source_gps(gps_run):
    good = [m['stamp_ns'] for m in gps_run['sent'] if m['kind'] == 'good']
    received = gps_run['received']
    assert [m['stamp_ns'] for m in received] == good
    for m in received:
        assert m['velocity'] == pytest.approx([2.0, 1.0, -0.5])   # ENU (1, 2, 0.5)
        assert m['frame_id'] == 'ned' and m['source'] == VelocityMeasurement.SOURCE_GPS
        assert m['world_valid'] and not (m['body_valid'] or m['position_valid']
                                         or m['attitude_valid'])
        assert m['velocity_std'] == pytest.approx(0.05)


def test_nan_and_too_fast_gps_velocities_are_dropped_and_counted(gps_run):
    bad = [m['stamp_ns'] for m in gps_run['sent'] if m['kind'] != 'good']
    assert len(bad) >= 8
    for m in gps_run['received']:
        assert m['rejected'] == sum(1 for stamp in bad if stamp < m['stamp_ns'])
    assert 'GPS velocity at' in gps_run['node_log']   # the throttled warning


def test_with_use_gps_the_node_exits_cleanly_on_sigint(gps_run):
    assert gps_run['node_returncode'] == 0, gps_run['node_log']


# ---- parameters ---------------------------------------------------------------------------

BAD_PARAMETERS = ['min_dt:=0.5', 'lowpass_alpha:=0.0', 'max_speed:=5']


@pytest.mark.parametrize('param', BAD_PARAMETERS)
def test_a_bad_parameter_stops_the_node_with_exit_code_2_and_says_why(ros_env, monkeypatch,
                                                                       capfd, param):
    """The node's real main, in this process (rclpy, its own domain); one process below."""
    from vaa_estimator import mc_quat_pos_control_node

    monkeypatch.setenv('ROS_DOMAIN_ID', ros_env['ROS_DOMAIN_ID'])
    with pytest.raises(SystemExit) as stopped:
        mc_quat_pos_control_node.main(['--ros-args', '-p', param])
    assert stopped.value.code == 2
    err = capfd.readouterr().err
    assert 'bad parameter' in err and param.split(':=')[0] in err, err


def test_a_bad_parameter_stops_the_node_process_with_exit_code_2_and_says_why(ros_env):
    param = BAD_PARAMETERS[-1]
    result = subprocess.run(
        [sys.executable, '-m', 'vaa_estimator.mc_quat_pos_control_node', '--ros-args',
         '-p', param], env=ros_env, capture_output=True, text=True, timeout=20, check=False)
    assert result.returncode == 2, result.stderr
    assert 'bad parameter' in result.stderr and param.split(':=')[0] in result.stderr
