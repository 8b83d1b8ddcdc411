"""A running graph (scripts/start.sh) driven from another shell with the `ros2` command.

What a user does in a second terminal: watch the IMU rate, switch the FSM
with `ros2 topic pub -1 /gs/fsm/command`, fly it with external setpoints in
state 20 (position form, velocity form clamped by the geofence), see a
setpoint without `mode` refused, see it hold when the publisher stops, stop
the motors with 99, and Ctrl-C the whole graph. Real processes over DDS
throughout; positions come from /sim/truth. Each flight fails past 30 deg of
true tilt (tests/flight_safety.py, from the sim's stats file at exit). The graph
runs in lockstep simulated time: rates are measured in simulated time, and the
wall-clock waits only bound a hang.
"""

from __future__ import annotations

import os
import re
import signal
import subprocess
import threading
import time
from pathlib import Path

import pytest
import yaml
from flight_safety import assert_upright, params_file

REPO = Path(__file__).resolve().parents[1]
POSITION_SP = ('{mode: 1, position: {x: 1.0, y: 0.5, z: -1.0}, yaw_mode: 1, yaw: 0.0}')
VELOCITY_SP = '{mode: 2, frame: 1, velocity: {x: 0.5}}'
NO_MODE_SP = '{position: {x: 1.0, y: 0.5, z: -1.0}}'


@pytest.fixture(scope='module')
def env(module_ros_env) -> dict[str, str]:
    return module_ros_env


def ros2(env, *args: str, timeout: float = 30.0) -> subprocess.CompletedProcess:
    return subprocess.run(['ros2', *args], env=env, capture_output=True, text=True,
                          timeout=timeout, check=False)


def echo_field(env, topic: str, field: str, raw: bool = False):
    """One field of the next message, as `ros2 topic echo --field` prints it (YAML, or text)."""
    result = ros2(env, 'topic', 'echo', topic, '--once', '--field', field, '--timeout', '10')
    assert result.returncode == 0, result.stderr
    # ros2 topic echo also reports lost messages on stdout ("A message was lost!!!" + tab lines)
    lines = [ln for ln in result.stdout.splitlines()
             if not ln.startswith(('A message was lost', '\t'))]
    text = '\n'.join(lines).split('\n---')[0]
    return text if raw else yaml.safe_load(text)


class Echo:
    """A running ``ros2 topic echo TOPIC --field FIELD --csv``: the latest line it printed.

    One process for the whole module, as a user leaves an echo open in a terminal, instead
    of a new ``ros2`` process (start-up and discovery: seconds on a busy 2-core machine)
    for every sample.
    """

    def __init__(self, env, topic: str, field: str, *qos: str) -> None:
        self.proc = subprocess.Popen(['ros2', 'topic', 'echo', topic, '--field', field,
                                      '--csv', '--no-lost-messages', *qos], env=env,
                                     stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
        self.lines: list[tuple[float, str]] = []
        threading.Thread(target=self._read, daemon=True).start()

    def _read(self) -> None:
        assert self.proc.stdout is not None
        for line in self.proc.stdout:
            if line.strip() and line.strip() != '---':
                self.lines.append((time.monotonic(), line.strip()))

    def latest(self, timeout: float = 10.0) -> str:
        """The first line printed after this call (a sample newer than the question)."""
        asked = time.monotonic()
        deadline = asked + timeout
        while time.monotonic() < deadline:
            if self.lines and self.lines[-1][0] > asked:
                return self.lines[-1][1]
            assert self.proc.poll() is None, self.proc.stderr.read() if self.proc.stderr else ''
            time.sleep(0.05)
        raise AssertionError(f'{self.proc.args[3]}: nothing echoed in {timeout} s')

    def stop(self) -> None:
        stop(self.proc)


@pytest.fixture(scope='module')
def truth(env, graph):
    """The true position [m, NED] from /sim/truth/low_rate (20 Hz of simulated time)."""
    echo = Echo(env, '/sim/truth/low_rate', 'position')
    yield echo
    echo.stop()


def position(truth: Echo) -> tuple[float, float, float]:
    x, y, z = (float(v) for v in truth.latest().split(','))
    return (x, y, z)


def fsm_state(env) -> int:
    return int(echo_field(env, '/gs/fsm/state', 'state'))


def hovering(env) -> bool:
    """The FSM is in 2 (False while the graph is not up yet: setup, discovery)."""
    try:
        return fsm_state(env) == 2
    except AssertionError:
        return False


def wait_for(predicate, timeout: float, what: str, period: float = 0.5):
    deadline = time.monotonic() + timeout
    last = None
    while time.monotonic() < deadline:
        last = predicate()
        if last:
            return last
        time.sleep(period)
    raise AssertionError(f'timed out after {timeout} s waiting for {what} (last: {last})')


def publisher(env, rate: int, values: str) -> subprocess.Popen:
    return subprocess.Popen(['ros2', 'topic', 'pub', '-r', str(rate), '/gs/setpoint/external',
                             'vaa_msgs/msg/TrajectorySetpoint', values], env=env,
                            stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True)


def stop(proc: subprocess.Popen) -> None:
    proc.send_signal(signal.SIGINT)
    try:
        proc.wait(timeout=10)
    except subprocess.TimeoutExpired:
        proc.kill()


@pytest.fixture(scope='module')
def graph(env, tmp_path_factory):
    script = tmp_path_factory.mktemp('script') / 'fly.txt'
    script.write_text('wait ready\n1\nwait 2\nsleep 600\n', encoding='utf-8')
    logs = tmp_path_factory.mktemp('log')
    log, stats = logs / 'start.log', logs / 'sim_stats.json'
    # test_99_stops_the_motors drops the vehicle from hover on purpose: the referee calls
    # that ground contact unsafe (and the sim would exit 1); this module asserts the tilt.
    params = params_file(logs, stats, extra={'sim': {'fail_on_unsafe': False}})
    with log.open('w', encoding='utf-8') as out:
        proc = subprocess.Popen(['bash', str(REPO / 'scripts' / 'start.sh'), '--script',
                                 str(script), '--no-status', '--params', str(params)],
                                env=env, stdout=out,
                                stderr=subprocess.STDOUT, stdin=subprocess.DEVNULL,
                                start_new_session=True)
        try:
            wait_for(lambda: hovering(env), 180, 'the FSM to hover (2) after take-off')
            yield proc, log, stats
        finally:
            if proc.poll() is None:
                os.killpg(proc.pid, signal.SIGINT)        # what Ctrl-C does in a terminal
                try:
                    proc.wait(timeout=60)
                except subprocess.TimeoutExpired:
                    os.killpg(proc.pid, signal.SIGKILL)
                    proc.wait()


def test_ros2_topic_hz_reports_about_200_hz_on_the_imu(env, graph):
    """In simulated time (--use-sim-time): the lockstep sim may run slower than real time."""
    proc = subprocess.Popen(['ros2', 'topic', 'hz', '--use-sim-time', '/uav/imu'], env=env,
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    time.sleep(6.0)
    stop(proc)
    out = proc.stdout.read()
    rates = [float(r) for r in re.findall(r'average rate: ([0-9.]+)', out)]
    assert rates, out
    assert 180.0 < rates[-1] < 220.0


def test_state_20_is_refused_until_an_external_setpoint_has_arrived(env, graph):
    r = ros2(env, 'topic', 'pub', '-1', '/gs/fsm/command', 'vaa_msgs/msg/FsmCommand',
             '{state: 20}')
    assert r.returncode == 0, r.stderr
    time.sleep(1.0)
    assert fsm_state(env) == 2
    assert 'external' in echo_field(env, '/gs/fsm/state', 'message', raw=True)


def test_external_position_setpoints_fly_the_vehicle_there(env, graph, truth):
    pub = publisher(env, 10, POSITION_SP)
    try:
        time.sleep(2.0)
        r = ros2(env, 'topic', 'pub', '-1', '/gs/fsm/command', 'vaa_msgs/msg/FsmCommand',
                 '{state: 20}')
        assert r.returncode == 0, r.stderr
        wait_for(lambda: fsm_state(env) == 20, 10, 'state 20')

        def there():
            x, y, z = position(truth)
            return abs(x - 1.0) < 0.15 and abs(y - 0.5) < 0.15 and abs(z + 1.0) < 0.15
        wait_for(there, 25, 'the vehicle at (1.0, 0.5, -1.0)')
        bad = ros2(env, 'topic', 'pub', '-1', '/gs/setpoint/external',
                   'vaa_msgs/msg/TrajectorySetpoint', NO_MODE_SP)
        assert bad.returncode == 0, bad.stderr
        wait_for(lambda: 'mode' in echo_field(env, '/gs/fsm/state', 'message', raw=True), 10,
                 'the refusal of a setpoint without mode')
    finally:
        stop(pub)


def test_external_velocity_setpoints_move_it_until_the_geofence_and_it_holds_after(env, graph,
                                                                                  truth):
    """The hold is seen in the FSM's output (FsmState.message keeps only the latest notice)."""
    x0 = position(truth)[0]                                  # about 1.0 m, from the last test
    pub = publisher(env, 10, VELOCITY_SP)
    try:
        wait_for(lambda: position(truth)[0] > x0 + 0.3, 15, 'motion along +x at 0.5 m/s')
        wait_for(lambda: position(truth)[0] > 1.5, 15, 'the geofence face at x = 1.7 m')
        xs = []
        for _ in range(6):                                   # 3-6 s at the face
            xs.append(position(truth)[0])
            time.sleep(0.3)
        # clamped at the face: the velocity limit lets the vehicle overshoot it by up to
        # about 0.1 m before it turns back (docs/GROUND_STATION.md, known limitation)
        assert max(xs) < 1.7 + 0.15 and min(xs) > 1.4
    finally:
        stop(pub)
    time.sleep(2.0)                                          # > 0.5 s without setpoints
    a = position(truth)
    time.sleep(2.0)
    b = position(truth)
    assert max(abs(p - q) for p, q in zip(a, b, strict=True)) < 0.1    # holding
    assert fsm_state(env) == 20
    _, log, _ = graph
    assert 'external setpoints stopped for 0.5 s: holding position' in log.read_text(
        encoding='utf-8').rsplit('external setpoints resumed', 1)[-1]


def test_99_stops_the_motors(env, graph):
    r = ros2(env, 'topic', 'pub', '-1', '/gs/fsm/command', 'vaa_msgs/msg/FsmCommand',
             '{state: 99}')
    assert r.returncode == 0, r.stderr

    def motors_off():
        return echo_field(env, '/uav/actuators', 'armed') is False
    wait_for(motors_off, 10, 'disarmed actuator commands')
    thrust = re.findall(r'-?[0-9.]+(?:e-?[0-9]+)?',
                        echo_field(env, '/uav/actuators', 'motor_thrust', raw=True))
    assert len(thrust) == 4 and all(float(t) == 0.0 for t in thrust)


def test_ctrl_c_stops_the_whole_graph(env, graph):
    proc, log, stats = graph
    os.killpg(proc.pid, signal.SIGINT)
    code = proc.wait(timeout=60)
    text = log.read_text(encoding='utf-8')
    assert code in (0, 130), text[-3000:]
    assert 'stopped after' in text
    assert_upright(stats, text)          # the module's whole flight, never past 30 deg


def test_ctrl_c_while_airborne_lands_first_then_stops_everything(ros_env, tmp_path):
    env = ros_env                        # a domain of its own, apart from the module's graph
    script = tmp_path / 'fly.txt'
    script.write_text('wait ready\n1\nwait 2\nsleep 600\n', encoding='utf-8')
    log, stats = tmp_path / 'start.log', tmp_path / 'sim_stats.json'
    params = params_file(tmp_path, stats)
    with log.open('w', encoding='utf-8') as out:
        proc = subprocess.Popen(['bash', str(REPO / 'scripts' / 'start.sh'), '--script',
                                 str(script), '--no-status', '--params', str(params)],
                                env=env, stdout=out,
                                stderr=subprocess.STDOUT, stdin=subprocess.DEVNULL,
                                start_new_session=True)
        try:
            wait_for(lambda: hovering(env), 180, 'the FSM to hover (2) after take-off')
            z = float(echo_field(env, '/sim/truth', 'position')['z'])
            assert z < -0.8                                       # airborne at about 1 m
            os.killpg(proc.pid, signal.SIGINT)                    # Ctrl-C in a terminal
            code = proc.wait(timeout=60)
        finally:
            if proc.poll() is None:
                os.killpg(proc.pid, signal.SIGKILL)
                proc.wait()
    text = log.read_text(encoding='utf-8')
    assert code in (0, 130), text[-3000:]
    assert 'Ctrl-C: landing first' in text
    assert text.index('Ctrl-C: landing first') < text.index('landed: quitting')
    assert 'disarmed' in text[text.index('Ctrl-C: landing first'):]
    assert_upright(stats, text)
