"""The estimator nodes run on the live simulator over DDS (real processes).

sim (hover, landed) -> radio_link (40 Hz Vicon) -> mc_quat_pos_control ->
av_estimator; a probe compares /uav/estimator/state with /sim/truth.
"""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import pytest
from processes import start_node as node
from processes import stop

NODES = Path(__file__).parent / 'nodes'


@pytest.fixture
def graph(ros_env):
    procs = [node('vaa_sim.sim_node', ros_env, 'scenario:=hover', 'seed:=2'),
             node('vaa_sim.radio_link_node', ros_env),
             node('vaa_estimator.mc_quat_pos_control_node', ros_env),
             node('vaa_estimator.av_estimator_node', ros_env)]
    yield procs
    for proc in procs:
        stop(proc)


def test_av_estimator_publishes_at_the_imu_rate_aided_and_matching_truth(ros_env, graph):
    result = subprocess.run([sys.executable, str(NODES / 'estimator_probe.py'),
                             '--duration', '8', '--warmup', '4'], env=ros_env,
                            capture_output=True, text=True, timeout=60, check=False)
    for proc in graph:
        assert proc.poll() is None, proc.stderr.read() if proc.stderr else 'a node died'
    assert result.returncode == 0, result.stderr
    stats = json.loads(result.stdout.strip().splitlines()[-1])
    assert stats['rate'] == pytest.approx(200.0, rel=0.02)
    assert stats['initialized'] and stats['inertial_aiding'] and stats['status'] == 2
    assert stats['compared'] > 1000
    assert stats['max_error_deg'] < 1.0


@pytest.mark.parametrize('module, param', [
    ('vaa_estimator.av_estimator_node', 'k1_v:=-1.0'),
    ('vaa_sim.sim_node', 'scenario:=no_such_scenario'),
])
def test_a_bad_parameter_stops_the_node_with_exit_code_2_and_one_fatal_line(
        ros_env, module, param):
    result = subprocess.run([sys.executable, '-m', module, '--ros-args', '-p', param],
                            env=ros_env, capture_output=True, text=True, timeout=30, check=False)
    assert result.returncode == 2
    fatal = [line for line in (result.stdout + result.stderr).splitlines() if 'FATAL' in line]
    assert len(fatal) == 1 and 'bad parameter' in fatal[0]
