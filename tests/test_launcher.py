"""scripts/launch.py with real processes: stopping, escalation, crashes, restarts, no orphans.

Most graphs run tests/nodes/launch_child.py (a plain process that does what its
options say) so the process handling is tested quickly; the last tests start
real ROS nodes over DDS, including the whole simulation graph.
"""

from __future__ import annotations

import json
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest
import yaml

REPO = Path(__file__).resolve().parents[1]
LAUNCH = REPO / 'scripts' / 'launch.py'
NODES = Path(__file__).parent / 'nodes'
CHILD = NODES / 'launch_child.py'


def child(*args: str) -> list[str]:
    return [sys.executable, str(CHILD), *args]


def node(name: str, *args: str, **keys) -> dict:
    return {'name': name, 'command': child(*args), 'group': 'uav', **keys}


def write_graph(tmp_path: Path, *nodes: dict, **top) -> Path:
    path = tmp_path / 'graph.yaml'
    path.write_text(yaml.safe_dump({'nodes': list(nodes), **top}, sort_keys=False))
    return path


def launch(graph: Path, env, *args: str, timeout: float = 60.0) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, str(LAUNCH), str(graph), *args], env=env,
                          capture_output=True, text=True, timeout=timeout, check=False)


def start_launcher(graph: Path, env, tmp_path: Path, *args: str) -> subprocess.Popen:
    out = open(tmp_path / 'launch.out', 'w')
    err = open(tmp_path / 'launch.err', 'w')
    return subprocess.Popen([sys.executable, str(LAUNCH), str(graph), *args], env=env,
                            stdout=out, stderr=err, text=True)


def alive(pid: int) -> bool:
    """A live process (zombies count as dead: they are only waiting to be reaped)."""
    try:
        stat = Path(f'/proc/{pid}/stat').read_text()
    except OSError:
        return False
    return stat.rsplit(')', 1)[1].split()[0] not in ('Z', 'X')


def pids(path: Path) -> list[int]:
    return [int(p) for p in path.read_text().split()] if path.exists() else []


def wait_for(predicate, timeout: float, what: str) -> None:
    deadline = time.monotonic() + timeout
    while not predicate():
        if time.monotonic() > deadline:
            raise AssertionError(f'timed out after {timeout} s waiting for {what}')
        time.sleep(0.05)


def finish(proc: subprocess.Popen, timeout: float = 30.0) -> int:
    try:
        return proc.wait(timeout=timeout)
    except subprocess.TimeoutExpired:
        proc.kill()
        proc.wait()
        raise


def test_sigint_to_the_launcher_stops_every_child_and_grandchild_and_exits_130(ros_env,
                                                                              tmp_path):
    pidfile, grandchildren = tmp_path / 'pids', tmp_path / 'grandchildren'
    graph = write_graph(
        tmp_path, node('one', '--pidfile', str(pidfile), '--spawn-child', str(grandchildren)),
        node('two', '--pidfile', str(pidfile)))
    proc = start_launcher(graph, ros_env, tmp_path)
    wait_for(lambda: len(pids(pidfile)) == 2 and len(pids(grandchildren)) == 1, 20,
             'both children and the grandchild')
    everyone = pids(pidfile) + pids(grandchildren)
    assert all(alive(p) for p in everyone)
    proc.send_signal(signal.SIGINT)
    assert finish(proc) == 130
    assert [p for p in everyone if alive(p)] == []
    out = (tmp_path / 'launch.out').read_text()
    assert out.count('stopping on SIGINT') == 2          # each child got SIGINT, once
    assert 'all 2 processes ended cleanly (exit code 130)' in (tmp_path / 'launch.err').read_text()


def test_a_nice_node_runs_at_that_niceness_and_the_others_at_the_launchers(ros_env, tmp_path):
    show = [sys.executable, '-c', 'import os, sys, time; '
            'print(sys.argv[1], "nice", os.nice(0), flush=True); time.sleep(60)']
    base = __import__('os').nice(0)
    graph = write_graph(
        tmp_path, {'name': 'low', 'command': [*show, 'low'], 'group': 'gs', 'ros_args': False,
                   'nice': 7},
        {'name': 'normal', 'command': [*show, 'normal'], 'group': 'gs', 'ros_args': False})
    result = launch(graph, ros_env, '--duration', '2')
    assert f'low nice {min(19, base + 7)}' in result.stdout
    assert f'normal nice {base}' in result.stdout


def test_sigterm_to_the_launcher_stops_the_graph_cleanly_and_exits_143(ros_env, tmp_path):
    pidfile = tmp_path / 'pids'
    graph = write_graph(tmp_path, node('one', '--pidfile', str(pidfile)))
    proc = start_launcher(graph, ros_env, tmp_path)
    wait_for(lambda: len(pids(pidfile)) == 1, 20, 'the child')
    proc.send_signal(signal.SIGTERM)
    assert finish(proc) == 143
    assert not alive(pids(pidfile)[0])
    assert 'stopping on SIGINT' in (tmp_path / 'launch.out').read_text()


def test_nodes_are_stopped_one_at_a_time_last_started_first(ros_env, tmp_path):
    log = tmp_path / 'stops'
    graph = write_graph(tmp_path, *(node(tag, '--stop-log', str(log), '--tag', tag,
                                         '--stop-delay', '0.3') for tag in ('a', 'b', 'c')))
    result = launch(graph, ros_env, '--duration', '1')
    assert result.returncode == 0, result.stderr
    events = [line.split() for line in log.read_text().splitlines()]
    assert [(tag, what) for tag, what, _ in events] == [
        ('c', 'sigint'), ('c', 'exit'), ('b', 'sigint'), ('b', 'exit'),
        ('a', 'sigint'), ('a', 'exit')]
    times = [float(t) for _, _, t in events]
    assert times == sorted(times)        # each SIGINT only after the previous node exited


def test_a_second_sigint_sends_sigterm_to_the_nodes_still_waiting_their_turn(ros_env,
                                                                            tmp_path):
    log = tmp_path / 'stops'
    graph = write_graph(tmp_path, node('waiting', '--stop-log', str(log), '--tag', 'waiting'),
                        node('stubborn', '--ignore-sigint', stop_timeout=20.0))
    proc = start_launcher(graph, ros_env, tmp_path)

    def started() -> bool:
        lines = (tmp_path / 'launch.out').read_text().splitlines()
        return all(any(line.startswith(f'[{name}]') and 'ros-args' in line for line in lines)
                   for name in ('waiting', 'stubborn'))
    wait_for(started, 20, 'both children')
    proc.send_signal(signal.SIGINT)
    wait_for(lambda: 'stopping the graph' in (tmp_path / 'launch.err').read_text(), 10,
             'the stop')
    time.sleep(0.5)                                   # stubborn ignored its SIGINT
    proc.send_signal(signal.SIGINT)
    assert finish(proc, timeout=15) == 1
    err = (tmp_path / 'launch.err').read_text()
    assert 'SIGINT again: escalating' in err
    assert 'stubborn stopped only after SIGTERM' in err
    assert 'waiting: sending SIGTERM at once (escalated)' in err
    assert 'waiting stopped only after SIGTERM' in err
    assert not log.exists()                           # waiting never got a SIGINT


def test_a_child_that_ignores_sigint_and_sigterm_is_escalated_to_sigkill(ros_env, tmp_path):
    pidfile = tmp_path / 'pids'
    graph = write_graph(tmp_path, node('stubborn', '--pidfile', str(pidfile), '--ignore-sigint',
                                       '--ignore-sigterm', stop_timeout=1.0, kill_timeout=1.0),
                        node('polite'))
    result = launch(graph, ros_env, '--duration', '1.5')
    assert result.returncode == 1, result.stderr
    assert 'stubborn did not stop within 1 s of SIGINT: sending SIGTERM' in result.stderr
    assert 'stubborn did not stop within 1 s of SIGTERM: sending SIGKILL' in result.stderr
    assert 'stubborn needed SIGKILL to stop' in result.stderr
    assert 'polite' not in result.stderr.split('exit code 1:')[1]      # it stopped cleanly
    assert not alive(pids(pidfile)[0])


def test_a_crashing_node_is_reported_with_its_exit_code_and_last_lines_and_stops_the_graph(
        ros_env, tmp_path):
    pidfile = tmp_path / 'pids'
    graph = write_graph(
        tmp_path, node('crasher', '--lines', '15', '--exit-after', '0.5', '--exit-code', '3'),
        node('steady', '--pidfile', str(pidfile)))
    result = launch(graph, ros_env)
    assert result.returncode == 1, result.stderr
    assert 'crasher died: exit code 3' in result.stderr
    report = [line.split('| ', 1)[1] for line in result.stderr.splitlines() if '  | ' in line]
    # its last 10 lines (stdout and stderr are two pipes: their relative order may vary)
    assert len(report) == 10 and report[-1] == 'exiting with code 3'
    assert {'line 13', 'line 14', 'line 15'} < set(report)
    assert not {f'line {i}' for i in range(1, 6)} & set(report)
    assert 'stopped after' in result.stderr and 'crasher died: exit code 3' in \
        result.stderr.splitlines()[-1]
    assert '[crasher]' in result.stdout and '[steady]' in result.stdout
    assert not alive(pids(pidfile)[0])


def test_the_restart_policy_restarts_a_failing_node_max_restarts_times_then_gives_up(
        ros_env, tmp_path):
    pidfile = tmp_path / 'pids'
    restart = {'policy': 'on-failure', 'max_restarts': 2, 'backoff': 0.2}
    graph = write_graph(tmp_path, node('flaky', '--pidfile', str(pidfile), '--exit-after', '0.1',
                                       '--exit-code', '4', restart=restart),
                        node('steady'))
    result = launch(graph, ros_env)
    assert result.returncode == 1, result.stderr
    assert len(pids(pidfile)) == 3                      # the first run and two restarts
    assert 'flaky: restart 1 (of 2) in 0.2 s' in result.stderr
    assert 'flaky: restart 2 (of 2) in 0.4 s' in result.stderr      # backoff doubles
    assert 'flaky is not restarted (restart policy on-failure after 2 restarts)' in result.stderr


def test_a_node_that_recovers_after_restarts_lets_the_graph_finish_with_exit_0(ros_env,
                                                                              tmp_path):
    counter = tmp_path / 'runs'
    graph = write_graph(tmp_path, node('flaky', '--fail-runs', '2', '--counter', str(counter),
                                       restart={'policy': 'on-failure', 'backoff': 0.1}))
    result = launch(graph, ros_env, '--duration', '2')
    assert result.returncode == 0, result.stderr
    assert counter.read_text() == '3'
    assert result.stderr.count('flaky died: exit code 1') == 2


def test_nodes_stop_on_sigint_even_when_the_launcher_inherited_sigint_ignored(ros_env, tmp_path):
    # what `bash -c 'launch.py ... &'` does to a background job: SIGINT ignored, inherited
    graph = write_graph(tmp_path, node('one'))
    result = subprocess.run([sys.executable, str(LAUNCH), str(graph), '--duration', '2'],
                            env=ros_env, capture_output=True, text=True, timeout=60,
                            check=False,
                            preexec_fn=lambda: signal.signal(signal.SIGINT, signal.SIG_IGN))
    assert result.returncode == 0, result.stderr
    assert 'needed SIGTERM' not in result.stderr
    assert '[one]    stopping on SIGINT' in result.stdout.splitlines()


def test_duration_stops_the_graph_cleanly_and_exits_0(ros_env, tmp_path):
    graph = write_graph(tmp_path, node('one', '--lines', '2'), node('two_longer_name'))
    start = time.monotonic()
    result = launch(graph, ros_env, '--duration', '3')
    elapsed = time.monotonic() - start
    assert result.returncode == 0, result.stderr
    assert 3.0 <= elapsed < 20.0
    assert 'stopping the graph: --duration 3 s elapsed' in result.stderr
    # prefixes are aligned on the longest name
    assert '[one]             line 1' in result.stdout.splitlines()
    assert any(line.startswith('[two_longer_name] ros-args: --ros-args -r __node:=two_longer_name')
               for line in result.stdout.splitlines())
    assert '[one]             a line on stderr' in result.stderr.splitlines()


def test_sigkill_of_the_launcher_leaves_no_orphan(ros_env, tmp_path):
    ros_env['TMPDIR'] = str(tmp_path)          # its parameter folder cannot be cleaned up
    pidfile = tmp_path / 'pids'
    graph = write_graph(tmp_path, node('one', '--pidfile', str(pidfile)),
                        node('two', '--pidfile', str(pidfile), '--ignore-sigint'))
    proc = start_launcher(graph, ros_env, tmp_path)
    wait_for(lambda: len(pids(pidfile)) == 2, 20, 'both children')
    children = pids(pidfile)
    proc.kill()
    proc.wait()
    wait_for(lambda: not any(alive(p) for p in children), 10, 'the orphans to die (PDEATHSIG)')


def test_the_console_node_reads_the_script_and_writes_unprefixed_and_its_exit_ends_the_graph(
        ros_env, tmp_path):
    script, pidfile = tmp_path / 'commands.txt', tmp_path / 'pids'
    script.write_text('1\n7\n')
    # the console node waits for the other one to be up, so the SIGINT that its end
    # causes does not catch the other one in Python's start-up (which exits 1 then)
    graph = write_graph(tmp_path, node('fsm', '--wait-for', str(pidfile), '--echo-stdin',
                                       console=True, group='gs'),
                        node('other', '--pidfile', str(pidfile)))
    result = launch(graph, ros_env, '--script', str(script))
    assert result.returncode == 0, result.stderr
    lines = result.stdout.splitlines()
    assert lines.index('got: 1') < lines.index('got: 7')          # the console's own stdout
    assert 'fsm finished: exit code 0; stopping the graph' in result.stderr
    assert '[fsm]    a line on stderr' in result.stderr.splitlines()   # its logs are prefixed


def test_record_starts_the_nodes_once_the_recorder_is_ready_and_stops_it_after_every_node(
        ros_env, tmp_path):
    pidfile, result_file = tmp_path / 'pids', tmp_path / 'recorder.json'
    bag = tmp_path / 'bag'
    graph = write_graph(tmp_path, node('one', '--pidfile', str(pidfile)),
                        node('two', '--pidfile', str(pidfile), '--ignore-sigint',
                             stop_timeout=0.5),
                        recorder={'command': child('--check-stopped', str(pidfile), '--result',
                                                   str(result_file), '--say', 'Recording...',
                                                   '--say-after', '1.5')})
    result = launch(graph, ros_env, '--record', str(bag), '--duration', '2')
    assert result.returncode == 1, result.stderr          # 'two' needed SIGTERM
    events = [line.split(']', 1)[1].strip() for line in result.stderr.splitlines()
              if line.startswith('[launch]')]
    order = [e.split(':')[0] + (' ready' if 'ready after' in e else '') for e in events
             if ': started' in e or ': ready after' in e]
    assert order == ['recorder', 'recorder ready', 'one', 'two']
    waited = float(next(e for e in events if 'ready after' in e).split()[-2])
    assert waited >= 1.5
    recorded = json.loads(result_file.read_text())
    assert len(recorded['pids']) == 2 and recorded['alive'] == []
    assert recorded['extra'] == [str(bag)]                     # DIR is the last argument


def test_a_recorder_that_never_says_it_is_ready_fails_the_launch_before_any_node_starts(
        ros_env, tmp_path):
    pidfile = tmp_path / 'pids'
    graph = write_graph(tmp_path, node('one', '--pidfile', str(pidfile)),
                        recorder={'command': child(), 'ready_timeout': 1.0})
    result = launch(graph, ros_env, '--record', str(tmp_path / 'bag'))
    assert result.returncode == 1, result.stderr
    assert "recorder: did not print 'Recording...' within 1 s; not starting the rest" \
        in result.stderr
    assert not pidfile.exists()                                # 'one' never started


def test_bad_graph_file_is_one_line_on_stderr_naming_the_node_and_field_and_exit_2(ros_env,
                                                                                  tmp_path):
    graph = write_graph(tmp_path, node('one', restart='sometimes'))
    result = launch(graph, ros_env)
    assert result.returncode == 2
    assert result.stderr.strip().splitlines() == [
        f"launch.py: error: {graph}: node 'one': restart.policy: 'sometimes' is not one of "
        f'never, on-failure, always']


def test_a_program_that_cannot_be_started_is_reported_and_the_graph_stops_with_exit_1(
        ros_env, tmp_path):
    pidfile = tmp_path / 'pids'
    graph = write_graph(tmp_path, node('one', '--pidfile', str(pidfile)),
                        {'name': 'ghost', 'command': [str(tmp_path / 'no_such_program')],
                         'group': 'gs'})
    result = launch(graph, ros_env)
    assert result.returncode == 1, result.stderr
    assert f'ghost: cannot start {tmp_path / "no_such_program"}' in result.stderr
    assert 'ghost could not be started' in result.stderr.splitlines()[-1]
    assert not any(alive(p) for p in pids(pidfile))


def test_talker_and_listener_wired_over_dds_through_the_launcher(ros_env, tmp_path):
    graph = write_graph(
        tmp_path,
        {'name': 'talker', 'command': [sys.executable, str(NODES / 'wiring_talker.py')],
         'namespace': '/uav', 'group': 'uav'},
        {'name': 'listener', 'command': [sys.executable, str(NODES / 'wiring_listener.py')],
         'args': ['estimator', '--count', '3'], 'ros_args': False, 'group': 'gs'})
    result = launch(graph, ros_env, '--duration', '40')
    assert result.returncode == 0, result.stderr
    assert 'listener finished: exit code 0' in result.stderr
    received = [line for line in result.stdout.splitlines() if line.startswith('[listener]')]
    assert len(json.loads(received[-1].split(']', 1)[1])) == 3


VEHICLE = ('sim', 'mc_quat_pos_control', 'av_estimator', 'mc_att_vel_controller')


@pytest.mark.parametrize(('options', 'processes'), [((), 5), (('--no-process-groups',), 8)])
def test_the_simulation_graph_starts_all_eight_nodes_and_exits_0_after_its_duration(
        ros_env, options, processes):
    # graphs/sim.yaml runs the four vehicle nodes in one process, `vehicle`
    result = launch(REPO / 'graphs' / 'sim.yaml', ros_env, '--duration', '8', *options,
                    timeout=90)
    assert result.returncode == 0, result.stderr[-3000:]
    lines = result.stderr.splitlines()
    grouped = not options
    width = len('[mc_att_vel_controller]' if not grouped else '[ground_station_fsm]') + 1
    for name, logger in [('sim', 'uav.sim'), ('radio_link', 'gs.radio_link'),
                         ('mc_quat_pos_control', 'uav.mc_quat_pos_control'),
                         ('av_estimator', 'uav.av_estimator'),
                         ('mc_att_vel_controller', 'uav.mc_att_vel_controller')]:
        shown = 'vehicle' if grouped and name in VEHICLE else name
        prefix = f'[{shown}]'.ljust(width)
        assert any(line.startswith(prefix + '[INFO]') and f'[{logger}]' in line
                   for line in lines), f'no log line of {name}'
    started = [line.split(']', 1)[1].split(':')[0].strip() for line in lines
               if line.startswith('[launch]') and ': started, pid' in line]
    ground = ['ground_station_fsm', 'status_line', 'phone_bridge']
    assert started == (['vehicle', 'radio_link', *ground] if grouped
                       else ['sim', 'radio_link', *VEHICLE[1:], *ground])
    assert f'all {processes} processes ended cleanly (exit code 0)' in lines[-1]


def test_only_namespace_and_params_reach_the_real_node(ros_env, tmp_path):
    override = tmp_path / 'override.yaml'
    override.write_text('radio_link:\n  ros__parameters:\n    latency: 0.05\n')
    result = launch(REPO / 'graphs' / 'sim.yaml', ros_env, '--only', 'gs', '--namespace',
                    'uav2', '--params', str(override), '--duration', '3')
    assert result.returncode == 0, result.stderr
    started = {line.split(']', 1)[1].split(':')[0].strip()
               for line in result.stderr.splitlines() if ': started' in line}
    assert started == {'radio_link', 'ground_station_fsm', 'status_line', 'phone_bridge'}  # gs
    assert any('[uav2.gs.radio_link]' in line and 'latency 50.0 +- 2.0 ms' in line
               for line in result.stderr.splitlines())


def test_namespace_moves_every_graph_topic_so_a_second_graph_runs_apart(ros_env, tmp_path):
    proc = start_launcher(REPO / 'graphs' / 'sim.yaml', ros_env, tmp_path, '--namespace', 'uav2',
                          '--skip', 'ground_station_fsm', '--skip', 'status_line',
                          '--duration', '40')
    try:
        def estimate() -> subprocess.CompletedProcess:
            return subprocess.run(['ros2', 'topic', 'echo', '--once', '--field', 'initialized',
                                   '/uav2/uav/estimator/state'], env=ros_env,
                                  capture_output=True, text=True, timeout=30, check=False)
        deadline = time.monotonic() + 30.0
        out = estimate()
        while out.stdout.split()[:1] != ['True'] and time.monotonic() < deadline:
            out = estimate()
        assert out.stdout.split()[:1] == ['True'], out.stderr   # it hears its own sim
        graph = yaml.safe_load((REPO / 'graphs' / 'sim.yaml').read_text())
        published = {'/uav/imu', '/uav/estimator/state', '/gs/estimator/state', '/sim/truth'}
        assert published <= set(graph['topics'])

        def topic_list() -> list[str]:
            return subprocess.run(['ros2', 'topic', 'list'], env=ros_env, capture_output=True,
                                  text=True, timeout=30, check=True).stdout.split()
        listed = topic_list()
        while not {'/uav2' + t for t in published} <= set(listed) and \
                time.monotonic() < deadline + 20.0:
            listed = topic_list()                              # discovery takes its time
        for topic in published:
            assert '/uav2' + topic in listed
        assert not [t for t in listed if t.startswith(('/uav/', '/gs/', '/sim/'))], listed
    finally:
        proc.send_signal(signal.SIGINT)
        assert finish(proc, 60) == 130, (tmp_path / 'launch.err').read_text()[-3000:]


def test_record_with_the_project_recorder_writes_a_bag_of_the_graph(ros_env, tmp_path):
    graph = write_graph(
        tmp_path, {'name': 'talker', 'command': [sys.executable, str(NODES / 'wiring_talker.py')],
                   'group': 'uav'})
    bag = tmp_path / 'bag'
    result = launch(graph, ros_env, '--record', str(bag), '--duration', '5')
    assert result.returncode == 0, result.stderr
    assert (bag / 'metadata.yaml').is_file()


# -- process groups (vaa_launch.ros_container) --------------------------------------------------


@pytest.fixture
def probe_env(ros_env, tmp_path) -> dict[str, str]:
    """ros_env with tests/nodes/group_probe.py installed as the package ``group_probe``.

    A dist-info declares its console script (what the container looks up) and
    an ament prefix holds ``lib/group_probe/group_probe`` (what the launcher
    and ``ros2 run`` look up; it runs the same main).
    """
    site = tmp_path / 'site'
    info = site / 'group_probe-0.1.dist-info'
    info.mkdir(parents=True)
    (info / 'METADATA').write_text('Metadata-Version: 2.1\nName: group-probe\nVersion: 0.1\n')
    (info / 'entry_points.txt').write_text('[console_scripts]\ngroup_probe = group_probe:main\n')
    prefix = tmp_path / 'prefix'
    index = prefix / 'share' / 'ament_index' / 'resource_index' / 'packages'
    index.mkdir(parents=True)
    (index / 'group_probe').write_text('')
    exe = prefix / 'lib' / 'group_probe' / 'group_probe'
    exe.parent.mkdir(parents=True)
    exe.write_text(f'#!{sys.executable}\nimport sys\nfrom group_probe import main\n'
                   f'sys.exit(main())\n')
    exe.chmod(0o755)
    env = dict(ros_env)
    env['PYTHONPATH'] = ':'.join(p for p in (str(NODES), str(site), env.get('PYTHONPATH'))
                                 if p)
    env['AMENT_PREFIX_PATH'] = ':'.join(p for p in (str(prefix), env.get('AMENT_PREFIX_PATH'))
                                        if p)
    return env


def probe(name: str, namespace: str, process: str | None = 'pair', **parameters) -> dict:
    spec = {'name': name, 'package': 'group_probe', 'executable': 'group_probe',
            'namespace': namespace, 'group': 'uav', 'parameters': parameters}
    if process:
        spec['process'] = process
    return spec


def ready_pids(text: str) -> dict[str, int]:
    """``probe NAME ready in pid PID`` lines: NAME -> PID."""
    out = {}
    for line in text.splitlines():
        if ']: probe ' in line and ' ready in pid ' in line:
            words = line.split(']: probe ', 1)[1].split()
            out[words[0]] = int(words[4].rstrip(','))
    return out


def started_pids(text: str) -> dict[str, int]:
    """``[launch] NAME: started, pid PID`` lines: NAME -> PID."""
    out = {}
    for line in text.splitlines():
        if line.startswith('[launch]') and ': started, pid ' in line:
            name, pid = line.split(']', 1)[1].split(': started, pid ')
            out[name.strip()] = int(pid)
    return out


def test_a_process_group_runs_two_nodes_in_one_process_with_their_own_names_and_parameters(
        probe_env, tmp_path):
    graph = write_graph(tmp_path, probe('alpha', '/uav', value=1), probe('beta', '/gs', value=2))
    proc = start_launcher(graph, probe_env, tmp_path)
    err = tmp_path / 'launch.err'
    try:
        wait_for(lambda: len(ready_pids(err.read_text())) == 2, 30, 'both probes')
        text = err.read_text()
        assert list(started_pids(text)) == ['pair']               # one process ...
        assert set(ready_pids(text).values()) == {started_pids(text)['pair']}   # ... both in it
        assert '[pair]' in text and '[uav.alpha]' in text and '[gs.beta]' in text

        def ros2(*args: str) -> subprocess.CompletedProcess:
            return subprocess.run(['ros2', *args, '--spin-time', '20'], env=probe_env,
                                  capture_output=True, text=True, timeout=60, check=False)
        for name in ('/uav/alpha', '/gs/beta'):     # returns once the node is discovered
            found = ros2('node', 'info', name)
            assert found.returncode == 0 and found.stdout.startswith(name), found.stderr
        assert ros2('param', 'get', '/uav/alpha', 'value').stdout == 'Integer value is: 1\n'
        assert ros2('param', 'get', '/gs/beta', 'value').stdout == 'Integer value is: 2\n'
    finally:
        proc.send_signal(signal.SIGINT)
        code = finish(proc)
    text = err.read_text()
    assert code == 130, text[-3000:]
    assert 'all 1 process ended cleanly (exit code 130)' in text
    assert 'Traceback' not in text


def probe_clocks(text: str) -> dict[str, list[float]]:
    """``probe NAME clock T`` lines: NAME -> the times its clock read."""
    out: dict[str, list[float]] = {}
    for line in text.splitlines():
        if ']: probe ' in line and ' clock ' in line:
            name, _, value = line.split(']: probe ', 1)[1].split()[:3]
            out.setdefault(name, []).append(float(value))
    return out


def test_the_sim_time_nodes_of_a_group_share_one_clock_subscription_and_all_follow_it(
        probe_env, tmp_path):
    timed = {'use_sim_time': True, 'clock_log': 0.5}
    graph = write_graph(tmp_path, probe('alpha', '/uav', **timed), probe('beta', '/gs', **timed))
    proc = start_launcher(graph, probe_env, tmp_path)
    err = tmp_path / 'launch.err'
    try:
        wait_for(lambda: len(ready_pids(err.read_text())) == 2, 30, 'both probes')
        driver = subprocess.run([sys.executable, str(NODES / 'sim_clock.py'), '--duration', '2'],
                                env=probe_env, capture_output=True, text=True, timeout=60,
                                check=False)
        assert driver.returncode == 0, driver.stderr
        record = json.loads(driver.stdout.strip().splitlines()[-1])
    finally:
        proc.send_signal(signal.SIGINT)
        finish(proc)
    clocks = probe_clocks(err.read_text())
    assert record['subscribers'] == 1              # one for the process, not one per node
    for name in ('alpha', 'beta'):                 # and both clocks run on /clock
        assert clocks.get(name) and 100.5 <= max(clocks[name]) <= record['last'] + 1e-6, clocks


def heard(text: str, name: str) -> int:
    """The last ``probe NAME heard N`` count."""
    counts = [int(line.rsplit(' ', 1)[1]) for line in text.splitlines()
              if f']: probe {name} heard ' in line]
    return counts[-1] if counts else 0


def test_a_topic_published_and_heard_in_one_group_is_delivered_directly_and_still_on_dds(
        probe_env, tmp_path):
    graph = write_graph(tmp_path, probe('alpha', '/uav', talk='/probe/count'),
                        probe('beta', '/gs', listen='/probe/count'))
    proc = start_launcher(graph, probe_env, tmp_path)
    err = tmp_path / 'launch.err'
    try:
        wait_for(lambda: heard(err.read_text(), 'beta') >= 50, 30, 'beta to hear 50 counts')
        echo = subprocess.run(['ros2', 'topic', 'echo', '--once', '/probe/count',
                               'std_msgs/msg/Int32'], env=probe_env, capture_output=True,
                              text=True, timeout=60, check=False)
    finally:
        proc.send_signal(signal.SIGINT)
        finish(proc)
    text = err.read_text()
    assert '/probe/count reaches beta by a direct call (in-process)' in text
    assert echo.returncode == 0 and echo.stdout.startswith('data: '), echo.stderr  # DDS too
    assert 'Traceback' not in text


def test_a_listener_moved_out_of_the_group_hears_the_topic_over_dds(probe_env, tmp_path):
    graph = write_graph(tmp_path, probe('alpha', '/uav', talk='/probe/count'),
                        probe('beta', '/gs', listen='/probe/count'))
    proc = start_launcher(graph, probe_env, tmp_path, '--own-process', 'beta')
    err = tmp_path / 'launch.err'
    try:
        wait_for(lambda: heard(err.read_text(), 'beta') >= 50, 30, 'beta to hear 50 counts')
    finally:
        proc.send_signal(signal.SIGINT)
        finish(proc)
    assert 'by a direct call' not in err.read_text()


def test_the_container_exits_0_on_sigint_and_2_on_a_parameter_error(probe_env):
    def container(*nodes: list[str]) -> subprocess.Popen:
        argv = [sys.executable, '-m', 'vaa_launch.ros_container', '--process', 'pair']
        for words in nodes:
            argv += ['--node', *words]
        return subprocess.Popen(argv, env=probe_env, stdout=subprocess.PIPE,
                                stderr=subprocess.PIPE, text=True)
    proc = container(['alpha', 'group_probe', 'group_probe', '--ros-args', '-r', '__node:=alpha'],
                     ['beta', 'group_probe', 'group_probe', '--ros-args', '-r', '__node:=beta',
                      '-r', '__ns:=/gs'])
    assert proc.stderr is not None
    seen: list[str] = []
    deadline = time.monotonic() + 30
    while sum(' ready in pid ' in line for line in seen) < 2 and time.monotonic() < deadline:
        seen.append(proc.stderr.readline())
    assert sum(' ready in pid ' in line for line in seen) == 2, seen
    proc.send_signal(signal.SIGINT)
    assert proc.wait(timeout=20) == 0
    rest = proc.stderr.read()
    assert 'Traceback' not in rest, rest
    bad = container(['alpha', 'group_probe', 'group_probe'],
                    ['beta', 'group_probe', 'group_probe', '--ros-args', '-r', '__node:=beta',
                     '-p', 'value:=not_an_int'])
    assert bad.wait(timeout=30) == 2
    err = bad.stderr.read() if bad.stderr else ''
    assert '[FATAL]' in err and '[beta]: bad parameter' in err, err
    assert 'Traceback' not in err


def test_a_grouped_node_that_raises_while_built_is_reported_by_name_and_the_launch_exits_1(
        probe_env, tmp_path):
    graph = write_graph(tmp_path, probe('alpha', '/uav'), probe('beta', '/gs', fail_at_start=True))
    result = launch(graph, probe_env, timeout=60)
    assert result.returncode == 1, result.stderr
    assert ('container pair: node beta failed: RuntimeError: beta: probe failure at '
            'construction') in result.stderr
    assert 'pair died: exit code 1' in result.stderr
    assert 'Traceback' in result.stderr


def test_a_grouped_node_whose_callback_raises_is_named_and_the_launch_exits_1(probe_env,
                                                                             tmp_path):
    graph = write_graph(tmp_path, probe('alpha', '/uav'), probe('beta', '/gs', fail_after=1.0))
    result = launch(graph, probe_env, timeout=60)
    assert result.returncode == 1, result.stderr
    assert ('container pair: node beta failed: RuntimeError: beta: probe failure in a '
            'callback') in result.stderr
    assert 'pair died: exit code 1' in result.stderr


def test_own_process_runs_a_grouped_node_in_a_process_of_its_own(probe_env, tmp_path):
    graph = write_graph(tmp_path, probe('alpha', '/uav'), probe('beta', '/gs'),
                        probe('gamma', '/gs'))
    result = launch(graph, probe_env, '--own-process', 'beta', '--duration', '3', timeout=60)
    assert result.returncode == 0, result.stderr
    started, ready = started_pids(result.stderr), ready_pids(result.stderr)
    assert list(started) == ['pair', 'beta']        # the group stands where alpha stands
    assert ready == {'alpha': started['pair'], 'beta': started['beta'],
                     'gamma': started['pair']}
    assert 'all 2 processes ended cleanly (exit code 0)' in result.stderr
    unknown = launch(graph, probe_env, '--own-process', 'nobody', timeout=30)
    assert unknown.returncode == 2
    assert unknown.stderr.strip() == (f'launch.py: error: --own-process: no node named nobody '
                                      f'in {graph}')
