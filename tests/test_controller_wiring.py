"""The live graph flies on its own estimator and controller, then fails safe.

sim -> radio_link -> mc_quat_pos_control -> av_estimator -> mc_att_vel_controller
-> sim, all real processes; a pilot process sends setpoints and ARM through
the ground-station topics and then goes silent: the vehicle must hold, then
land and disarm (issue 5's setpoint failsafe). A pilot on the simulator's RC
transmitter flies the manual modes, and losing the transmitter lands it.
The estimator-death test starts the graph itself (scripts/launch.py
graphs/sim.yaml, av_estimator in a process of its own). Every node but the
sim runs on the sim's /clock (use_sim_time, as in the graph), and the pilots
count in simulated time. Every flight fails past 30 deg of true tilt, from
the sim's stats file (tests/flight_safety.py).
"""

from __future__ import annotations

import json
import os
import re
import signal
import subprocess
import sys
import threading
import time
from pathlib import Path

import pytest
import yaml
from flight_safety import FAST_SIM, TEST_REAL_TIME_FACTOR, assert_upright, params_file, sim_param
from processes import start_node as node
from processes import stop

REPO = Path(__file__).resolve().parents[1]
SIM_TIME = 'use_sim_time:=true'      # graphs/sim.yaml: every node but the sim on /clock

NODES = Path(__file__).parent / 'nodes'
MODE_MANUAL, MODE_LAND, MODE_HOLD, MODE_MANUAL_VELOCITY = 0, 3, 4, 5
FAILSAFE_NONE, FAILSAFE_SETPOINT_TIMEOUT, FAILSAFE_SETPOINT_LOST = 0, 1, 2
FAILSAFE_ESTIMATOR_INVALID, FAILSAFE_RC_LOST = 3, 4


def run_pilot(procs, env, script: str, *args: str, timeout: float = 240.0) -> dict:
    """Run a pilot from tests/nodes to its end; check it and every node; its JSON summary."""
    result = subprocess.run([sys.executable, str(NODES / script), *args], env=env,
                            capture_output=True, text=True, timeout=timeout, check=False)
    for proc in procs:
        assert proc.poll() is None, proc.stderr.read() if proc.stderr else 'a node died'
    assert result.returncode == 0, result.stderr
    return json.loads(result.stdout.strip().splitlines()[-1])


def start_vehicle(env, stats: Path, *controller_params: str) -> list[subprocess.Popen]:
    """sim (writing ``stats``), radio_link, the two estimator nodes and the controller."""
    return [node('vaa_sim.sim_node', env, 'scenario:=hover', 'seed:=4', sim_param(stats),
                 FAST_SIM),
            node('vaa_sim.radio_link_node', env, SIM_TIME),
            node('vaa_estimator.mc_quat_pos_control_node', env, SIM_TIME),
            node('vaa_estimator.av_estimator_node', env, SIM_TIME),
            node('vaa_controller.mc_att_vel_controller_node', env, SIM_TIME,
                 *controller_params)]


def land_and_check(procs: list[subprocess.Popen], stats: Path) -> dict:
    """Stop every node (the sim writes its stats file) and fail past 30 deg of true tilt."""
    for proc in procs:
        stop(proc)
    sim = procs[0]
    log = sim.stderr.read() if sim.stderr and not sim.stderr.closed else ''
    return assert_upright(stats, log)


@pytest.fixture
def stats(tmp_path) -> Path:
    return tmp_path / 'sim_stats.json'


@pytest.fixture
def graph(ros_env, stats):
    procs = start_vehicle(ros_env, stats)
    yield procs
    for proc in procs:
        stop(proc)


def test_it_takes_off_then_holds_lands_and_disarms_when_the_setpoints_stop(ros_env, graph,
                                                                           stats):
    seen = run_pilot(graph, ros_env, 'controller_pilot.py', '--fly', '7', '--listen', '14')
    assert seen['alt_when_silent'] > 0.7                      # flew up to about 1 m
    statuses = [tuple(s) for s in seen['status']]
    assert (MODE_HOLD, FAILSAFE_SETPOINT_TIMEOUT) in statuses
    assert (MODE_LAND, FAILSAFE_SETPOINT_LOST) in statuses
    assert statuses.index((MODE_HOLD, FAILSAFE_SETPOINT_TIMEOUT)) < statuses.index(
        (MODE_LAND, FAILSAFE_SETPOINT_LOST))
    assert seen['armed'] is False                             # disarmed after touchdown
    assert seen['alt'] < 0.05
    land_and_check(graph, stats)


def test_kill_stops_the_motors_at_once_and_keeps_them_off(ros_env, graph, stats):
    seen = run_pilot(graph, ros_env, 'controller_pilot.py', '--fly', '6', '--listen', '2',
                     '--kill')
    assert seen['alt_when_silent'] > 0.7
    after = seen['after_kill']
    assert after, 'no actuator message after KILL'
    off = [entry for entry in after if not entry[1]]
    # the first disarmed command within 100 ms of simulated time (command stamps)
    assert off and off[0][0] < 0.1, after[:10]
    first_off = after.index(off[0])
    assert all(not armed and thrust == 0.0 for _, armed, thrust in after[first_off:])
    assert seen['armed'] is False
    land_and_check(graph, stats)       # motors off at 1 m: it falls, but must not tumble


class Launched:
    """scripts/launch.py on a graph file, its output lines collected by a thread."""

    def __init__(self, args: list[str], env: dict[str, str]):
        self.popen = subprocess.Popen([sys.executable, str(REPO / 'scripts' / 'launch.py'),
                                       *args, '--color', 'never'], env=env,
                                      stdout=subprocess.PIPE, stderr=subprocess.STDOUT,
                                      stdin=subprocess.DEVNULL, text=True,
                                      start_new_session=True)
        self.lines: list[str] = []
        self.thread = threading.Thread(target=self._read, daemon=True)
        self.thread.start()

    def _read(self) -> None:
        assert self.popen.stdout is not None
        for line in self.popen.stdout:
            self.lines.append(line.rstrip('\n'))

    def text(self) -> str:
        return '\n'.join(self.lines)

    def pid_of(self, name: str, timeout: float = 60.0) -> int:
        """The pid in the launcher's '[launch] NAME: started, pid N' line."""
        deadline = time.monotonic() + timeout
        pattern = re.compile(rf'\[launch\]\s+{name}: started.*, pid (\d+)')
        while time.monotonic() < deadline:
            for line in list(self.lines):
                if found := pattern.search(line):
                    return int(found.group(1))
            assert self.popen.poll() is None, f'the launcher ended: {self.text()[-3000:]}'
            time.sleep(0.1)
        raise AssertionError(f'no pid for {name} in {timeout} s: {self.text()[-3000:]}')

    def stop(self) -> int:
        if self.popen.poll() is None:
            self.popen.send_signal(signal.SIGINT)          # what Ctrl-C does
            try:
                self.popen.wait(timeout=60)
            except subprocess.TimeoutExpired:
                os.killpg(self.popen.pid, signal.SIGKILL)
                self.popen.wait()
        self.thread.join(timeout=5)
        return self.popen.returncode


def test_when_the_estimator_dies_in_flight_it_lands_upright_on_the_imu_and_disarms(ros_env,
                                                                                  tmp_path):
    """The shipped graph, with av_estimator in a process of its own (--own-process).

    In graphs/sim.yaml the estimator shares the `vehicle` process with the sim and
    the controller, so killing its process alone needs --own-process. The graph's
    `restart: never` would make the launcher stop the whole graph when a node dies
    (and the sim with it, mid-air); the copy here gives av_estimator an on-failure
    policy whose restart is 10 minutes away: it stays dead for the whole test, and
    the rest of the graph flies on. The launcher checks that the nodes of a process
    group share one restart policy before it applies --own-process, so the copy also
    drops av_estimator's `process:` key (what --own-process does). The ground
    station (FSM, status line) is skipped: the pilot is the ground station here.
    """
    stats = tmp_path / 'sim_stats.json'
    graph = yaml.safe_load((REPO / 'graphs' / 'sim.yaml').read_text(encoding='utf-8'))
    estimator = next(n for n in graph['nodes'] if n['name'] == 'av_estimator')
    estimator['restart'] = {'policy': 'on-failure', 'max_restarts': 1, 'backoff': 600.0}
    estimator.pop('process')
    graph_file = tmp_path / 'sim_estimator_stays_dead.yaml'
    graph_file.write_text(yaml.safe_dump(graph, sort_keys=False), encoding='utf-8')
    params = params_file(tmp_path, stats, {'sim': {'scenario': 'hover', 'seed': 4,
                                                    'real_time_factor': TEST_REAL_TIME_FACTOR}})
    launched = Launched([str(graph_file), '--own-process', 'av_estimator', '--skip',
                         'ground_station_fsm', '--skip', 'status_line', '--params',
                         str(params)], ros_env)
    pilot = None
    try:
        estimator_pid = launched.pid_of('av_estimator')
        vehicle_pid = launched.pid_of('vehicle')
        assert estimator_pid != vehicle_pid
        pilot = subprocess.Popen([sys.executable, str(NODES / 'controller_pilot.py'),
                                  '--fly', '16', '--listen', '4', '--mark', '6'], env=ros_env,
                                 stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
        assert pilot.stdout.readline().strip() == 'ARM sent', launched.text()[-3000:]
        # 6 s of simulated flight: climbing to and holding 1 m
        assert pilot.stdout.readline().strip() == 'flown 6 s', launched.text()[-3000:]
        os.kill(estimator_pid, signal.SIGKILL)            # av_estimator dies, no goodbye
        out, err = pilot.communicate(timeout=240)         # wall time: bounds a hang only
        assert launched.popen.poll() is None, launched.text()[-3000:]   # the graph flies on
    finally:
        if pilot is not None and pilot.poll() is None:
            pilot.kill()
        launched.stop()
    log = launched.text()
    assert pilot.returncode == 0, err
    seen = json.loads(out.strip().splitlines()[-1])
    assert seen['max_alt'] > 0.7
    statuses = [tuple(s) for s in seen['status']]
    assert (MODE_LAND, FAILSAFE_ESTIMATOR_INVALID) in statuses
    assert seen['alt'] < 0.05                             # on the ground
    assert seen['armed'] is False                         # and disarmed
    assert seen['max_tilt_deg'] < 15.0                    # upright all the way
    # only the estimator died: the vehicle process (sim, controller) ran to the end
    assert re.search(r'\[launch\]\s+av_estimator died', log), log[-3000:]
    assert not re.search(r'\[launch\]\s+vehicle died', log), log[-3000:]
    assert_upright(stats, log)


def test_a_pilot_flies_the_rc_sticks_and_a_lost_transmitter_lands_and_disarms(ros_env, graph,
                                                                                stats):
    seen = run_pilot(graph, ros_env, 'rc_pilot.py')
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
    land_and_check(graph, stats)


def test_the_pid_baseline_velocity_law_flies_the_live_graph_too(ros_env, stats):
    procs = start_vehicle(ros_env, stats, 'velocity_law:=pid')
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
    assert_upright(stats, procs[0].stderr.read() if procs[0].stderr else '')
