"""The live graph flies on its own estimator and controller, then fails safe.

sim -> radio_link -> mc_quat_pos_control -> av_estimator -> mc_att_vel_controller
-> sim, all real processes; a pilot process sends setpoints and ARM through
the ground-station topics and then goes silent: the vehicle must hold, then
land and disarm (issue 5's setpoint failsafe). A pilot on the simulator's RC
transmitter flies the manual modes, and losing the transmitter lands it.
"""

from __future__ import annotations

import json
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest
from processes import start_node as node
from processes import stop

NODES = Path(__file__).parent / 'nodes'
MODE_MANUAL, MODE_LAND, MODE_HOLD, MODE_MANUAL_VELOCITY = 0, 3, 4, 5
FAILSAFE_NONE, FAILSAFE_SETPOINT_TIMEOUT, FAILSAFE_SETPOINT_LOST = 0, 1, 2
FAILSAFE_ESTIMATOR_INVALID, FAILSAFE_RC_LOST = 3, 4


def run_pilot(procs, env, script: str, *args: str, timeout: float = 90.0) -> dict:
    """Run a pilot from tests/nodes to its end; check it and every node; its JSON summary."""
    result = subprocess.run([sys.executable, str(NODES / script), *args], env=env,
                            capture_output=True, text=True, timeout=timeout, check=False)
    for proc in procs:
        assert proc.poll() is None, proc.stderr.read() if proc.stderr else 'a node died'
    assert result.returncode == 0, result.stderr
    return json.loads(result.stdout.strip().splitlines()[-1])


@pytest.fixture
def graph(ros_env):
    procs = [node('vaa_sim.sim_node', ros_env, 'scenario:=hover', 'seed:=4'),
             node('vaa_sim.radio_link_node', ros_env),
             node('vaa_estimator.mc_quat_pos_control_node', ros_env),
             node('vaa_estimator.av_estimator_node', ros_env),
             node('vaa_controller.mc_att_vel_controller_node', ros_env)]
    yield procs
    for proc in procs:
        stop(proc)


def test_it_takes_off_then_holds_lands_and_disarms_when_the_setpoints_stop(ros_env, graph):
    seen = run_pilot(graph, ros_env, 'controller_pilot.py', '--fly', '7', '--listen', '14')
    assert seen['alt_when_silent'] > 0.7                      # flew up to about 1 m
    statuses = [tuple(s) for s in seen['status']]
    assert (MODE_HOLD, FAILSAFE_SETPOINT_TIMEOUT) in statuses
    assert (MODE_LAND, FAILSAFE_SETPOINT_LOST) in statuses
    assert statuses.index((MODE_HOLD, FAILSAFE_SETPOINT_TIMEOUT)) < statuses.index(
        (MODE_LAND, FAILSAFE_SETPOINT_LOST))
    assert seen['armed'] is False                             # disarmed after touchdown
    assert seen['alt'] < 0.05


def test_kill_stops_the_motors_at_once_and_keeps_them_off(ros_env, graph):
    seen = run_pilot(graph, ros_env, 'controller_pilot.py', '--fly', '6', '--listen', '2',
                     '--kill')
    assert seen['alt_when_silent'] > 0.7
    after = seen['after_kill']
    assert after, 'no actuator message after KILL'
    off = [entry for entry in after if not entry[1]]
    assert off and off[0][0] < 0.1                 # the first disarmed command within 100 ms
    first_off = after.index(off[0])
    assert all(not armed and thrust == 0.0 for _, armed, thrust in after[first_off:])
    assert seen['armed'] is False


def test_when_the_estimator_dies_in_flight_it_lands_upright_on_the_imu_and_disarms(ros_env,
                                                                                  graph):
    pilot = subprocess.Popen([sys.executable, str(NODES / 'controller_pilot.py'),
                              '--fly', '16', '--listen', '4'], env=ros_env,
                             stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    try:
        assert pilot.stdout.readline().strip() == 'ARM sent'
        time.sleep(6.0)                                   # climbing to and holding 1 m
        estimator = graph[3]
        estimator.send_signal(signal.SIGKILL)             # av_estimator dies, no goodbye
        out, err = pilot.communicate(timeout=60)
    finally:
        if pilot.poll() is None:
            pilot.kill()
    assert pilot.returncode == 0, err
    seen = json.loads(out.strip().splitlines()[-1])
    assert seen['max_alt'] > 0.7
    statuses = [tuple(s) for s in seen['status']]
    assert (MODE_LAND, FAILSAFE_ESTIMATOR_INVALID) in statuses
    assert seen['alt'] < 0.05                             # on the ground
    assert seen['armed'] is False                         # and disarmed
    assert seen['max_tilt_deg'] < 15.0                    # upright all the way


def test_a_pilot_flies_the_rc_sticks_and_a_lost_transmitter_lands_and_disarms(ros_env, graph):
    seen = run_pilot(graph, ros_env, 'rc_pilot.py', timeout=120.0)
    statuses = [tuple(s) for s in seen['status']]
    # MANUAL before arming, armed and on the attitude sticks, then the velocity sticks,
    # then the failsafe landing, then MANUAL again once disarmed
    assert statuses[0] == statuses[-1] == (MODE_MANUAL, FAILSAFE_NONE)
    assert statuses.index((MODE_MANUAL_VELOCITY, FAILSAFE_NONE)) < statuses.index(
        (MODE_LAND, FAILSAFE_RC_LOST))
    assert 0.7 < seen['alt_attitude'] < 1.3            # the pilot's throttle held about 1 m
    assert seen['max_manual_tilt_deg'] < 5.0            # centred attitude sticks: level
    assert seen['v_north_forward'] == pytest.approx(0.5 * 2.0, abs=0.3)   # stick x 2 m/s
    assert seen['alt_when_lost'] > 0.5
    assert seen['armed'] is False and seen['alt'] < 0.05    # landed on its own, disarmed


def test_the_pid_baseline_velocity_law_flies_the_live_graph_too(ros_env):
    procs = [node('vaa_sim.sim_node', ros_env, 'scenario:=hover', 'seed:=4'),
             node('vaa_sim.radio_link_node', ros_env),
             node('vaa_estimator.mc_quat_pos_control_node', ros_env),
             node('vaa_estimator.av_estimator_node', ros_env),
             node('vaa_controller.mc_att_vel_controller_node', ros_env, 'velocity_law:=pid')]
    try:
        seen = run_pilot(procs, ros_env, 'controller_pilot.py', '--fly', '7', '--listen', '12')
        assert 0.8 < seen['alt_when_silent'] < 1.2           # position hold at 1 m
        assert seen['max_tilt_deg'] < 10.0
        assert seen['armed'] is False and seen['alt'] < 0.05  # the failsafes still land it
    finally:
        for proc in procs:
            stop(proc)
    log = procs[-1].stderr.read() if procs[-1].stderr else ''
    assert 'velocity law pid' in log
