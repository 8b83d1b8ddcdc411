"""The ``ros2`` command (scripts/bin/ros2) against real node processes over DDS.

Every ``ros2`` call is its own process on the test's private ROS_DOMAIN_ID; the other
end is a real node (tests/nodes/ros2_cli_probe.py) or another ``ros2`` process.
Discovery has no daemon to lean on, so list-type calls get a generous ``--spin-time``.
"""

from __future__ import annotations

import importlib
import json
import queue
import re
import subprocess
import sys
import threading
import time
from collections.abc import Callable
from pathlib import Path

import pytest
import yaml
from processes import stop

from vaa_ros2cli.parsers import build_parser

REPO = Path(__file__).resolve().parents[1]
ROS2 = REPO / 'scripts' / 'bin' / 'ros2'
PROBE = Path(__file__).parent / 'nodes' / 'ros2_cli_probe.py'
LIST_SPIN = '4'
DISPATCHER = importlib.import_module('vaa_ros2cli.__main__')   # `ros2 ...`


class Lines:
    """The stdout lines of a running process, collected by a thread, waited on with deadlines."""

    def __init__(self, proc: subprocess.Popen) -> None:
        self.proc = proc
        self.seen: list[str] = []
        self._queue: queue.Queue[str] = queue.Queue()
        threading.Thread(target=self._read, daemon=True).start()

    def _read(self) -> None:
        for line in self.proc.stdout:
            self._queue.put(line.rstrip('\n'))

    def wait_for(self, accept: Callable[[str], bool], timeout: float) -> str | None:
        deadline = time.monotonic() + timeout
        while (left := deadline - time.monotonic()) > 0:
            try:
                line = self._queue.get(timeout=min(left, 0.2))
            except queue.Empty:
                continue
            self.seen.append(line)
            if accept(line):
                return line
        return None


def ros2(*args: str, env: dict[str, str], timeout: float = 60) -> subprocess.CompletedProcess:
    return subprocess.run([str(ROS2), *args], env=env, capture_output=True, text=True,
                          timeout=timeout, check=False)


def ros2_parallel(*commands: list[str], env: dict[str, str]) -> list[subprocess.CompletedProcess]:
    """Run several ``ros2`` calls at once (each is mostly waiting for discovery)."""
    procs = [subprocess.Popen([str(ROS2), *c], env=env, stdout=subprocess.PIPE,
                              stderr=subprocess.PIPE, text=True) for c in commands]
    results = []
    for command, proc in zip(commands, procs, strict=True):
        out, err = proc.communicate(timeout=60)
        results.append(subprocess.CompletedProcess(command, proc.returncode, out, err))
    return results


def start_ros2(*args: str, env: dict[str, str]) -> subprocess.Popen:
    return subprocess.Popen([str(ROS2), *args], env=env, stdout=subprocess.PIPE,
                            stderr=subprocess.PIPE, text=True)


def start_probe(env: dict[str, str], *params: str) -> tuple[subprocess.Popen, Lines]:
    args = [sys.executable, str(PROBE)]
    if params:
        args += ['--ros-args', *[a for p in params for a in ('-p', p)]]
    proc = subprocess.Popen(args, env=env, stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                            text=True)
    return proc, Lines(proc)


@pytest.fixture
def probe(ros_env):
    proc, lines = start_probe(ros_env)
    yield lines
    stop(proc)


def one_message(yaml_output: str) -> dict:
    first, sep, _ = yaml_output.partition('---\n')
    assert sep, f'no message separator in: {yaml_output!r}'
    return yaml.safe_load(first)


def run_in_process(args: list[str], capsys) -> tuple[int, str, str]:
    """The ``ros2`` dispatcher's ``main(args)`` in this process: (exit code, stdout, stderr)."""
    try:
        code = DISPATCHER.main(args)
    except SystemExit as exc:                  # argparse's --help and usage errors
        code = exc.code
    out, err = capsys.readouterr()
    return code, out, err


def test_the_ros2_command_prints_its_help_and_exits_0(ros_env):
    """One real process: the scripts/bin/ros2 shim -> python -m vaa_ros2cli wiring."""
    result = ros2('--help', env=ros_env)
    assert result.returncode == 0, result.stderr
    assert result.stdout.startswith('usage: ros2 [-h]')
    assert '  topic      Various topic related sub-commands' in result.stdout


def test_help_of_every_command_and_verb_exits_0(capsys):
    """In process: the dispatcher's main, for every command and verb the parser knows."""
    parser = build_parser()
    commands = [['--help']]
    top = next(a for a in parser._actions if a.dest == 'command')
    for name, command in top.choices.items():
        if name == 'bag':  # handed to vaa_ros2cli.bag, tested with it
            continue
        commands.append([name, '--help'])
        verbs = next(a for a in command._actions if a.dest == 'verb')
        commands += [[name, verb, '--help'] for verb in verbs.choices]
    assert len(commands) >= 18
    for args in commands:
        code, out, err = run_in_process(args, capsys)
        assert code == 0, (args, err)
        assert out.startswith('usage: ros2'), args
        if len(args) > 1:
            assert out.startswith(f"usage: ros2 {' '.join(args[:-1])} "), (args, out[:80])


def test_a_trajectory_setpoint_published_at_20_hz_is_echoed_once_as_yaml(ros_env):
    values = ('{header: auto, mode: 1, position: {x: 1.0, y: 0.5, z: -1.0}, yaw_mode: 1, '
              'yaw: 0.25}')
    pub = start_ros2('topic', 'pub', '-r', '20', '/gs/setpoint/external',
                     'vaa_msgs/msg/TrajectorySetpoint', values, env=ros_env)
    try:
        echo = ros2('topic', 'echo', '--once', '--timeout', '40', '--spin-time', '30',
                    '/gs/setpoint/external', env=ros_env)
    finally:
        stop(pub)
    assert echo.returncode == 0, echo.stderr
    msg = one_message(echo.stdout)
    assert list(msg) == ['header', 'mode', 'frame', 'position', 'velocity', 'acceleration',
                         'yaw_mode', 'yaw', 'yaw_rate']
    assert msg['mode'] == 1 and msg['yaw_mode'] == 1 and msg['yaw'] == 0.25
    assert msg['position'] == {'x': 1.0, 'y': 0.5, 'z': -1.0}
    assert msg['velocity'] == {'x': 0.0, 'y': 0.0, 'z': 0.0}
    assert abs(msg['header']['stamp']['sec'] - time.time()) < 120, 'header: auto not stamped'
    out = pub.stdout.read()
    assert out.startswith('publisher: beginning loop\npublishing #1: '
                          'vaa_msgs.msg.TrajectorySetpoint(header=std_msgs.msg.Header(')
    assert 'position=geometry_msgs.msg.Vector3(x=1.0, y=0.5, z=-1.0)' in out


def test_a_twist_is_echoed_with_an_explicit_type_as_one_field_and_as_csv(ros_env):
    pub = start_ros2('topic', 'pub', '-r', '20', '/cmd_vel', 'geometry_msgs/msg/Twist',
                     '{linear: {x: 2.0}, angular: {z: 1.8}}', env=ros_env)
    try:
        field, csv = ros2_parallel(
            ['topic', 'echo', '/cmd_vel', 'geometry_msgs/msg/Twist', '--once', '--field',
             'linear', '--timeout', '40', '--spin-time', '30'],
            ['topic', 'echo', '/cmd_vel', 'geometry_msgs/Twist', '--once', '--csv',
             '--timeout', '40', '--spin-time', '30'], env=ros_env)
    finally:
        stop(pub)
    assert field.returncode == 0, field.stderr
    assert field.stdout == 'x: 2.0\ny: 0.0\nz: 0.0\n---\n'
    assert csv.returncode == 0, csv.stderr
    assert csv.stdout == '2.0,0.0,0.0,0.0,0.0,1.8\n'


def test_hz_on_a_200_hz_publisher_reports_about_200(ros_env):
    proc, _ = start_probe(ros_env, 'imu_rate:=200.0')
    hz = start_ros2('topic', 'hz', '/probe/imu', env=ros_env)
    try:
        lines = Lines(hz)
        reports = []
        deadline = time.monotonic() + 45
        while len(reports) < 3 and time.monotonic() < deadline:
            line = lines.wait_for(lambda s: s.startswith('average rate: '), 5)
            if line:
                stats = lines.wait_for(lambda s: s.startswith('\tmin: '), 5)
                reports.append((line, stats))
    finally:
        stop(hz)
        stop(proc)
    assert len(reports) == 3, f'hz printed: {lines.seen} {hz.stderr.read()}'
    for rate_line, stats_line in reports:
        assert re.fullmatch(r'average rate: \d+\.\d{3}', rate_line)
        assert re.fullmatch(r'\tmin: \d+\.\d{3}s max: \d+\.\d{3}s std dev: \d+\.\d{5}s '
                            r'window: \d+', stats_line), stats_line
    rate = float(reports[-1][0].split()[-1])
    assert 160.0 < rate < 240.0, reports


def test_topic_and_node_lists_show_the_probe_and_info_counts_its_endpoints(ros_env, probe):
    assert probe.wait_for(lambda s: 'ready' in s, 30), 'probe did not start'
    listing, info, verbose, unknown, nodes, all_nodes = ros2_parallel(
        ['topic', 'list', '-t', '--spin-time', LIST_SPIN],
        ['topic', 'info', '/gs/fsm/command', '--spin-time', '30'],
        ['topic', 'info', '-v', '/probe/imu', '--spin-time', '30'],
        ['topic', 'info', '/no/such/topic', '--spin-time', '1'],
        ['node', 'list', '--spin-time', LIST_SPIN],
        ['node', 'list', '-a', '--spin-time', LIST_SPIN], env=ros_env)
    assert listing.returncode == 0, listing.stderr
    lines = listing.stdout.splitlines()
    assert '/gs/fsm/command [vaa_msgs/msg/FsmCommand]' in lines
    assert '/probe/imu [sensor_msgs/msg/Imu]' in lines
    assert lines == sorted(lines)
    assert info.returncode == 0, info.stderr
    assert info.stdout.splitlines() == ['Type: vaa_msgs/msg/FsmCommand', 'Publisher count: 0',
                                        'Subscription count: 1']
    assert verbose.returncode == 0, verbose.stderr
    assert 'Publisher count: 1\n\nNode name: ros2_cli_probe\n' in verbose.stdout
    assert 'Endpoint type: PUBLISHER' in verbose.stdout
    assert '  Reliability: BEST_EFFORT' in verbose.stdout
    assert unknown.returncode == 1
    assert unknown.stderr == "Unknown topic '/no/such/topic'\n"
    assert nodes.returncode == 0, nodes.stderr
    assert '/ros2_cli_probe' in nodes.stdout.splitlines()
    assert '_ros2cli_' not in nodes.stdout  # the ros2 processes' own nodes are hidden
    assert '/_ros2cli_' in all_nodes.stdout


def test_pub_once_reaches_a_subscriber_of_gs_fsm_command(ros_env, probe):
    assert probe.wait_for(lambda s: 'ready' in s, 30), 'probe did not start'
    result = ros2('topic', 'pub', '-1', '/gs/fsm/command', 'vaa_msgs/msg/FsmCommand',
                  '{state: 2}', env=ros_env)
    assert result.returncode == 0, result.stderr
    assert result.stdout.splitlines()[-3:] == [
        'publisher: beginning loop',
        "publishing #1: vaa_msgs.msg.FsmCommand(header=std_msgs.msg.Header(stamp="
        "builtin_interfaces.msg.Time(sec=0, nanosec=0), frame_id=''), state=2, source='')",
        '']
    received = probe.wait_for(lambda s: s.startswith('{"state"'), 20)
    assert received is not None, f'probe saw: {probe.seen}'
    assert json.loads(received) == {'state': 2, 'source': ''}


BAD_FIELDS = [
    ('{stat: 2}', "'stat'"),
    ('{state: 300}', "'state'"),
    ("{state: 'two'}", "'state'"),
    ('{header: {stamp: {sec: 1.5}}}', "'header.stamp.sec'"),
]


@pytest.mark.parametrize(('values', 'named'), BAD_FIELDS)
def test_a_bad_field_is_a_one_line_error_naming_it(capsys, values, named):
    """In process (the values themselves: vaa_tools/test/test_ros2_values.py)."""
    code, out, err = run_in_process(['topic', 'pub', '-1', '/gs/fsm/command',
                                     'vaa_msgs/msg/FsmCommand', values], capsys)
    assert code == 1
    assert err.count('\n') == 1, err
    assert err.startswith(f'Failed to populate field {named}: ')
    assert 'publisher: beginning loop' not in out


def test_a_bad_field_given_to_the_ros2_command_is_a_one_line_error_and_nothing_is_published(
        ros_env):
    values, named = BAD_FIELDS[-1]
    result = ros2('topic', 'pub', '-1', '/gs/fsm/command', 'vaa_msgs/msg/FsmCommand', values,
                  env=ros_env, timeout=30)
    assert result.returncode == 1
    assert result.stderr.count('\n') == 1, result.stderr
    assert result.stderr.startswith(f'Failed to populate field {named}: ')
    assert 'publisher: beginning loop' not in result.stdout


def test_an_unknown_message_type_is_a_one_line_error(capsys):
    code, _, err = run_in_process(['topic', 'pub', '-1', '/x', 'vaa_msgs/msg/NoSuchType'],
                                  capsys)
    assert code == 1
    assert err.count('\n') == 1 and "'vaa_msgs/msg/NoSuchType'" in err


def test_interface_show_prints_the_trajectory_setpoint_constants(ros_env):
    result = ros2('interface', 'show', 'vaa_msgs/msg/TrajectorySetpoint', env=ros_env)
    assert result.returncode == 0, result.stderr
    lines = result.stdout.splitlines()
    for constant in ('MODE_POSITION=1', 'MODE_VELOCITY=2', 'MODE_POSITION_VELOCITY=3',
                     'YAW_ANGLE=1', 'FRAME_BODY=2'):
        assert any(line.startswith(f'uint8 {constant}') for line in lines), constant
    start = lines.index('geometry_msgs/Vector3 position      # [m] see the frame note above')
    assert lines[start + 1:start + 4] == ['\tfloat64 x', '\tfloat64 y', '\tfloat64 z']


def test_param_list_get_and_set_on_a_running_node(ros_env, probe):
    assert probe.wait_for(lambda s: 'ready' in s, 30), 'probe did not start'
    listing, gain, count, label, enabled, missing = ros2_parallel(
        ['param', 'list', '/ros2_cli_probe', '--spin-time', '30'],
        ['param', 'get', '/ros2_cli_probe', 'gain', '--spin-time', '30'],
        ['param', 'get', 'ros2_cli_probe', 'count', '--spin-time', '30'],
        ['param', 'get', '/ros2_cli_probe', 'label', '--spin-time', '30'],
        ['param', 'get', '/ros2_cli_probe', 'enabled', '--spin-time', '30'],
        ['param', 'get', '/no_such_node', 'gain', '--spin-time', '1'], env=ros_env)
    assert listing.returncode == 0, listing.stderr
    for name in ('count', 'enabled', 'gain', 'label', 'use_sim_time', 'weights'):
        assert f'  {name}' in listing.stdout.splitlines()
    assert gain.stdout == 'Double value is: 1.5\n'
    assert count.stdout == 'Integer value is: 3\n'
    assert label.stdout == 'String value is: x\n'
    assert enabled.stdout == 'Boolean value is: True\n'
    assert missing.returncode == 1 and missing.stderr == 'Node not found\n'

    ok, text, wrong_type = ros2_parallel(
        ['param', 'set', '/ros2_cli_probe', 'gain', '2.5', '--spin-time', '30'],
        ['param', 'set', '/ros2_cli_probe', 'label', 'hello', '--spin-time', '30'],
        ['param', 'set', '/ros2_cli_probe', 'count', 'not-a-number', '--spin-time', '30'],
        env=ros_env)
    assert ok.returncode == 0 and ok.stdout == 'Set parameter successful\n', ok.stderr
    assert text.returncode == 0, text.stderr
    assert wrong_type.returncode == 1
    assert wrong_type.stderr.startswith('Setting parameter failed: ')
    assert wrong_type.stderr.count('\n') == 1

    out_of_range = ros2('param', 'set', '/ros2_cli_probe', 'gain', '20.0', '--spin-time', '30',
                        env=ros_env)
    assert out_of_range.returncode == 1
    assert out_of_range.stderr.startswith('Setting parameter failed: ')
    gain, label = ros2_parallel(['param', 'get', '/ros2_cli_probe', 'gain', '--spin-time', '30'],
                                ['param', 'get', '/ros2_cli_probe', 'label', '--spin-time',
                                 '30'], env=ros_env)
    assert gain.stdout == 'Double value is: 2.5\n'
    assert label.stdout == 'String value is: hello\n'


def test_the_shim_defers_to_a_real_ros2cli_when_one_is_importable(ros_env, tmp_path):
    site = tmp_path / 'site'
    (site / 'ros2cli').mkdir(parents=True)
    (site / 'ros2cli' / '__init__.py').write_text('')
    (site / 'ros2cli' / 'cli.py').write_text(
        'import sys\n\ndef main():\n    print("ros2cli main", sys.argv[1:])\n    return 0\n')
    real_bin = tmp_path / 'bin'
    real_bin.mkdir()
    real = real_bin / 'ros2'
    real.write_text('#!/usr/bin/env bash\necho "real ros2 $*"\n')
    real.chmod(0o755)
    env = dict(ros_env, PYTHONPATH=f"{site}:{ros_env.get('PYTHONPATH', '')}")

    env['PATH'] = f"{ROS2.parent}:{real_bin}:{ros_env['PATH']}"
    assert ros2('topic', 'list', env=env).stdout == 'real ros2 topic list\n'
    env['PATH'] = f"{ROS2.parent}:{ros_env['PATH']}"  # importable, but no other executable
    assert ros2('node', 'list', env=env).stdout == "ros2cli main ['node', 'list']\n"
    env['VAA_ROS2_SUBSET'] = '1'
    assert ros2('--help', env=env).stdout.startswith('usage: ros2 [-h]')
