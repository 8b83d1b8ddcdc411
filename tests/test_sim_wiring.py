"""The live sim node publishes its sensors at their rates and obeys actuator commands.

Real processes over DDS: the sim node (its installed console script) and a
probe node measuring rates from the header stamps (simulated time). A
test that lifts the vehicle fails past 30 deg of true tilt (tests/flight_safety.py).
"""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import pytest
from flight_safety import assert_upright, sim_param
from processes import start_node, stop

NODES = Path(__file__).parent / 'nodes'


def stop_and_read(proc: subprocess.Popen) -> str:
    if proc.returncode is not None:            # stopped and read already
        return ''
    stop(proc)
    return proc.communicate()[1]


def probe(env, *args: str, timeout: float = 60.0) -> dict:
    result = subprocess.run([sys.executable, str(NODES / 'sim_probe.py'), *args], env=env,
                            capture_output=True, text=True, timeout=timeout, check=False)
    assert result.returncode == 0, result.stderr
    return json.loads(result.stdout.strip().splitlines()[-1])


@pytest.fixture
def stats(tmp_path) -> Path:
    return tmp_path / 'sim_stats.json'


@pytest.fixture
def sim(ros_env, stats):
    proc = start_node('vaa_sim.sim_node', ros_env, 'scenario:=hover', 'seed:=3',
                      sim_param(stats))
    yield proc
    stop_and_read(proc)


def test_live_sim_publishes_imu_at_200_hz_mag_at_75_hz_and_vicon_at_100_hz(ros_env, sim):
    stats = probe(ros_env, '--duration', '8', '--warmup', '2')
    assert sim.poll() is None, stop_and_read(sim)
    assert stats['/uav/imu']['rate'] == pytest.approx(200.0, rel=0.01)
    assert stats['/uav/mag']['rate'] == pytest.approx(75.0, rel=0.02)
    assert stats['/gs/mocap/pose']['rate'] == pytest.approx(100.0, rel=0.05)
    assert stats['/sim/truth']['rate'] == pytest.approx(200.0, rel=0.01)
    assert stats['imu_frame'] == 'base_link'
    assert stats['imu_acc_z'] == pytest.approx(9.81, abs=0.3)      # landed, FLU: +g up


def test_armed_thrust_above_weight_lifts_the_vehicle_and_disarmed_thrust_does_not(
        ros_env, sim, stats):
    still = probe(ros_env, '--duration', '5', '--thrust', '6.0')        # not armed
    assert still['truth_z'] is not None, 'no /sim/truth received'
    assert still['truth_z'] == pytest.approx(0.0, abs=1e-9)
    climb = probe(ros_env, '--duration', '5', '--thrust', '6.0', '--armed')   # 24 N > 14.7 N
    assert climb['truth_z'] < -0.5
    log = stop_and_read(sim)
    assert_upright(stats, log)                  # the project rule: never past 30 deg
