"""The real ground_station_fsm node flies a scripted stdin and obeys FsmCommand over DDS.

Real processes on a private DDS domain: the FSM node and
tests/nodes/fsm_vehicle_stub.py (a stand-in vehicle that follows the
setpoints, answers ARM/DISARM/KILL, reports every /gs/fsm/state it receives
and publishes FsmCommand on request, as ``ros2 topic pub`` would); then the
FSM with the real simulator, radio link, estimator and controller (the stub
only observing: FSM states, controller status, Vicon position), typing 1, 2,
7, 3: take-off, hover, one figure-eight, land; there the FSM hears the
estimator state and the controller status through the radio (/gs/...).
That live flight runs as graphs/sim.yaml runs it: every node but the sim on
the sim's /clock (use_sim_time; lockstep simulated time), its script waits for
states rather than sleeping wall-clock seconds, and it fails past 30 deg of
true tilt (tests/flight_safety.py, from the sim's stats file).
"""

from __future__ import annotations

import json
import subprocess
import sys
import threading
import time
from collections.abc import Callable
from pathlib import Path

import pytest
from flight_safety import FAST_SIM, assert_upright, sim_param
from processes import start_node, stop

NODES = Path(__file__).parent / 'nodes'
ARM, DISARM = 1, 2
SIM_TIME = 'use_sim_time:=true'      # graphs/sim.yaml: every node but the sim on /clock


class Proc:
    """A process whose stdout and stderr lines are collected by two threads."""

    def __init__(self, args: list[str], env: dict[str, str]):
        self.popen = subprocess.Popen(args, env=env, stdin=subprocess.PIPE,
                                      stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                                      text=True)
        self.lines: list[str] = []
        self.err_lines: list[str] = []
        self.threads = [threading.Thread(target=self._read, args=(stream, into), daemon=True)
                        for stream, into in ((self.popen.stdout, self.lines),
                                             (self.popen.stderr, self.err_lines))]
        for thread in self.threads:
            thread.start()

    @staticmethod
    def _read(stream, into: list[str]) -> None:
        for line in stream:
            into.append(line.rstrip('\n'))

    def write(self, text: str) -> None:
        assert self.popen.stdin is not None
        self.popen.stdin.write(text)
        self.popen.stdin.flush()

    def close_stdin(self) -> None:
        assert self.popen.stdin is not None
        self.popen.stdin.close()

    def wait_for_log(self, text: str, timeout: float) -> bool:
        """True once a stderr line (where the ROS logger writes) contains ``text``."""
        deadline = time.monotonic() + timeout
        while time.monotonic() < deadline:
            if any(text in line for line in list(self.err_lines)):
                return True
            if self.popen.poll() is not None:
                break
            time.sleep(0.05)
        return any(text in line for line in list(self.err_lines))

    def stop(self) -> str:
        """Ctrl-C (then SIGKILL); returns stderr."""
        stop(self.popen)
        for thread in self.threads:
            thread.join(timeout=5)
        return '\n'.join(self.err_lines)


class Graph:
    """The FSM node and the vehicle stub (or the stub observing a real vehicle)."""

    def __init__(self, env: dict[str, str], observe: bool = False):
        stub = [sys.executable, str(NODES / 'fsm_vehicle_stub.py')]
        self.stub = Proc(stub + (['--observe'] if observe else []), env)
        fsm = [sys.executable, '-m', 'ground_station_fsm.ground_station_fsm_node', '--ros-args']
        # with the real vehicle, the estimate and the controller status come over the
        # radio's 10 Hz telemetry, as in graphs/sim.yaml
        radio = ['-r', '/uav/estimator/state:=/gs/estimator/state',
                 '-r', '/uav/control/status:=/gs/control/status', '-p', SIM_TIME]
        self.fsm = Proc(fsm + (radio if observe else ['-p', 'touchdown_time:=0.5']), env)

    def ready(self) -> None:
        """Discovery done: the stub has the FSM's state, the FSM all three vehicle inputs."""
        self.wait('the FSM state at the stub', lambda: bool(self.states()), 30)
        for line in ('vehicle: mocap pose received', 'vehicle: estimator healthy',
                     'vehicle: controller status received'):
            self.wait(line, lambda line=line: any(x.startswith(line) for x in self.fsm.lines),
                      30)

    def records(self) -> list[dict]:
        return [json.loads(line) for line in list(self.stub.lines) if line.startswith('{')]

    def states(self) -> list[dict]:
        return [r for r in self.records() if 'state' in r]

    def sequence(self) -> list[int]:
        seq: list[int] = []
        for r in self.states():
            if not seq or seq[-1] != r['state']:
                seq.append(r['state'])
        return seq

    def commands(self) -> list[int]:
        return [r['command'] for r in self.records() if 'command' in r]

    def wait(self, what: str, predicate: Callable[[], bool], timeout: float) -> None:
        deadline = time.monotonic() + timeout
        while time.monotonic() < deadline:
            if predicate():
                return
            for proc in (self.stub, self.fsm):
                assert proc.popen.poll() is None, f'{what}: a process died: {proc.stop()}'
            time.sleep(0.05)
        statuses = [r for r in self.records() if 'armed' in r]
        raise AssertionError(f'{what} not seen in {timeout} s; states {self.sequence()}; '
                             f'fsm said {self.fsm.lines[-8:]}; controller {statuses[-6:]}')

    def wait_state(self, code: int, timeout: float, source: str | None = None) -> None:
        def seen() -> bool:
            last = self.states()[-1:] or [{}]
            return last[0].get('state') == code and (source is None
                                                     or last[0].get('from') == source)
        self.wait(f'state {code}', seen, timeout)


@pytest.fixture
def graph(ros_env):
    g = Graph(ros_env)
    try:
        g.ready()
        yield g
    finally:
        g.stub.stop()
        g.fsm.stop()


def test_a_scripted_stdin_takes_off_hovers_lands_and_refuses_42(graph):
    graph.fsm.write('sleep 0.5\n42\n1\nsleep 5\n2\n3\n')
    graph.fsm.close_stdin()
    graph.wait('landing and idle', lambda: graph.sequence()[-2:] == [3, 0], 40)
    assert graph.sequence() == [0, 1, 2, 3, 0]
    assert all(r['state'] != 42 for r in graph.states())
    said = graph.fsm.lines
    refusal = next(i for i, line in enumerate(said) if line.startswith('refused 42'))
    assert 'no state 42' in said[refusal]
    take_off = next(i for i, line in enumerate(said) if line.startswith('accepted 1 takeoff'))
    assert refusal < take_off
    assert any('hover height reached' in line for line in said)
    assert any(line.startswith('stdin closed') for line in said)
    states = graph.states()
    assert next(r for r in states if r['state'] == 2)['from'] == 'auto'
    assert states[-1]['message'].startswith('landed and disarmed')
    commands = graph.commands()
    assert ARM in commands and commands.index(ARM) < commands.index(DISARM)
    time.sleep(1.0)
    assert graph.fsm.popen.poll() is None          # the end of the script does not stop it


def test_an_fsm_command_from_another_process_changes_the_state(graph):
    graph.fsm.write('1\n')
    graph.wait_state(2, 30)
    graph.fsm.write('7\n')
    graph.wait_state(7, 10)
    graph.stub.write('fsm 2 test-publisher\n')
    graph.wait_state(2, 10, source='test-publisher')
    graph.stub.write('fsm 42\n')
    graph.wait('the refusal of 42', lambda: any(
        'refused 42 (/gs/fsm/command)' in r['message'] for r in graph.states()), 10)
    assert graph.states()[-1]['state'] == 2
    assert any(line.startswith('accepted 2 hover (test-publisher)') for line in graph.fsm.lines)
    graph.fsm.write('3\n')
    graph.wait_state(0, 30)
    graph.fsm.write('q\n')
    assert graph.fsm.popen.wait(timeout=15) == 0
    assert 'quitting' in graph.fsm.lines


@pytest.fixture
def stats(tmp_path) -> Path:
    return tmp_path / 'sim_stats.json'


@pytest.fixture
def live(ros_env, stats):
    vehicle = [start_node('vaa_sim.sim_node', ros_env, 'scenario:=hover', 'seed:=4',
                          sim_param(stats), FAST_SIM),
               start_node('vaa_sim.radio_link_node', ros_env, SIM_TIME),
               start_node('vaa_estimator.mc_quat_pos_control_node', ros_env, SIM_TIME),
               start_node('vaa_estimator.av_estimator_node', ros_env, SIM_TIME),
               # a CPU hiccup on a shared machine must not trip the estimator failsafe
               start_node('vaa_controller.mc_att_vel_controller_node', ros_env, SIM_TIME,
                          'estimator_timeout:=0.5')]
    g = Graph(ros_env, observe=True)
    try:
        g.ready()
        yield g, vehicle
    finally:
        g.stub.stop()
        g.fsm.stop()
        for proc in vehicle:
            stop(proc)


def test_typing_1_2_7_3_flies_take_off_hover_a_figure_eight_and_a_landing(live, stats):
    graph, vehicle = live
    # waits for the states, not wall-clock sleeps: the flight runs in simulated time
    graph.fsm.write('1\nwait 2 120\nsleep 1\n2\n7\nwait 2 120\n3\n')
    graph.wait('landing and idle', lambda: graph.sequence()[-2:] == [3, 0], 300)
    for proc in vehicle:
        assert proc.poll() is None, proc.stderr.read() if proc.stderr else 'a node died'
    assert graph.sequence() == [0, 1, 2, 7, 2, 3, 0]
    state, track, figure = 0, [], []
    for record in graph.records():
        state = record.get('state', state)
        if 'position' in record:
            track.append(record['position'])
            if state == 7:
                figure.append(record['position'])
    altitude = [-z for _, _, z in track]
    assert 0.9 < max(altitude) < 1.15
    assert abs(altitude[-1]) < 0.05                       # on the ground at the end
    x, y = [p[0] for p in figure], [p[1] for p in figure]
    assert 2.2 < max(x) - min(x) < 2.6 and 1.0 < max(y) - min(y) < 1.4   # 2.4 m x 1.2 m
    assert max(map(abs, x + y)) < 1.7                     # inside the fence
    statuses = [r for r in graph.records() if 'armed' in r]
    assert any(r['armed'] for r in statuses) and not statuses[-1]['armed']
    assert any('figure8 done' in line for line in graph.fsm.lines)
    for proc in vehicle:
        stop(proc)                        # the sim writes its stats file at exit
    sim = vehicle[0]
    assert_upright(stats, sim.stderr.read() if sim.stderr else '')


class TtyFsm:
    """The FSM node on a pseudo-terminal, as `scripts/start.sh` gives it the user's terminal."""

    def __init__(self, env: dict[str, str]):
        import os
        import pty
        master, slave = pty.openpty()
        args = [sys.executable, '-m', 'ground_station_fsm.ground_station_fsm_node', '--ros-args',
                '-p', 'touchdown_time:=0.5']
        self.popen = subprocess.Popen(args, env=env, stdin=slave, stdout=slave,
                                      stderr=subprocess.DEVNULL, close_fds=True)
        os.close(slave)
        self.master = master
        self.text = ''
        self.thread = threading.Thread(target=self._read, daemon=True)
        self.thread.start()

    def _read(self) -> None:
        import os
        while True:
            try:
                chunk = os.read(self.master, 4096)
            except OSError:                  # the node closed the terminal
                return
            if not chunk:
                return
            self.text += chunk.decode('utf-8', 'replace')

    def type(self, line: str) -> None:
        import os
        os.write(self.master, (line + '\n').encode())

    def wait_for(self, text: str, timeout: float, after: int = 0) -> int:
        """Wait until ``text`` appears at or after offset ``after``; its offset."""
        deadline = time.monotonic() + timeout
        while time.monotonic() < deadline:
            at = self.text.find(text, after)
            if at >= 0:
                return at
            assert self.popen.poll() is None, f'the FSM died: {self.text[-2000:]!r}'
            time.sleep(0.05)
        raise AssertionError(f'{text!r} not shown in {timeout} s; the terminal shows '
                             f'{self.text[-1500:]!r}')


def test_on_a_terminal_the_prompt_follows_the_state_and_q_quits(ros_env):
    import os
    stub = Proc([sys.executable, str(NODES / 'fsm_vehicle_stub.py')], ros_env)
    fsm = TtyFsm(ros_env)
    try:
        # the vehicle's inputs may be announced before or after the first prompt; the
        # prompt is redrawn under each announcement
        at = fsm.wait_for('vehicle: estimator healthy', 30)
        at = fsm.wait_for('[0 idle]> ', 10, at)
        fsm.type('42')
        at = fsm.wait_for('refused 42', 10, at)
        fsm.type('1')
        at = fsm.wait_for('accepted 1 takeoff', 10, at)
        at = fsm.wait_for('[2 hover]> ', 30, at)        # redrawn when the state changed
        fsm.type('3')
        at = fsm.wait_for('landed and disarmed', 30, at)
        fsm.wait_for('[0 idle]> ', 10, at)
        fsm.type('q')
        assert fsm.popen.wait(timeout=15) == 0, fsm.text[-2000:]
    finally:
        stop(fsm.popen)
        stub.stop()
        os.close(fsm.master)
