"""The launcher's pure part: graph validation, substitutions, parameters, command lines.

No process is started here (tests/test_launcher.py does that); a fake ament
prefix in tmp_path stands in for the install tree.
"""

from __future__ import annotations

import os
import tempfile
from pathlib import Path

import pytest
import yaml

from vaa_launch import cli
from vaa_launch.ament import find_executable, find_package_share, substitute
from vaa_launch.errors import GraphError
from vaa_launch.params import parameter_value, read_param_sections, section_applies
from vaa_launch.plan import build_plan, load_overrides, namespace_remaps, plan_node
from vaa_launch.schema import Graph, RestartPolicy, load_graph, parse_graph, select_nodes
from vaa_launch.supervise import describe_exit

REPO = Path(__file__).resolve().parents[4]


@pytest.fixture
def prefix(tmp_path) -> dict[str, str]:
    """An ament prefix with package ``demo`` (executable ``talker``, config/demo.yaml)."""
    root = tmp_path / 'install'
    (root / 'share' / 'ament_index' / 'resource_index' / 'packages').mkdir(parents=True)
    (root / 'share' / 'ament_index' / 'resource_index' / 'packages' / 'demo').write_text('')
    (root / 'share' / 'demo' / 'config').mkdir(parents=True)
    (root / 'share' / 'demo' / 'config' / 'demo.yaml').write_text(
        '# comment\ntalker:\n  ros__parameters:\n    rate: 1e-3   # s\n    label: hi\n'
        'other:\n  ros__parameters:\n    rate: 5.0\n')
    exe = root / 'lib' / 'demo' / 'talker'
    exe.parent.mkdir(parents=True)
    exe.write_text('#!/bin/sh\n')
    exe.chmod(0o755)
    (root / 'lib' / 'demo' / 'notes.txt').write_text('not executable')
    return {'AMENT_PREFIX_PATH': f'{tmp_path / "empty"}{os.pathsep}{root}', 'HOME': '/home/x'}


def graph_of(tmp_path: Path, *nodes: dict, **top) -> Graph:
    path = tmp_path / 'graph.yaml'
    path.write_text(yaml.safe_dump({'nodes': list(nodes), **top}, sort_keys=False))
    return load_graph(path)


def talker(**keys) -> dict:
    return {'name': 'talker', 'package': 'demo', 'executable': 'talker', 'group': 'uav', **keys}


def error_of(tmp_path: Path, *nodes: dict, **top) -> str:
    with pytest.raises(GraphError) as info:
        graph_of(tmp_path, *nodes, **top)
    return str(info.value)


# -- graph validation ---------------------------------------------------------------------


def test_a_valid_node_gets_the_documented_defaults(tmp_path):
    graph = graph_of(tmp_path, talker())
    node = graph.nodes[0]
    assert (node.namespace, node.console, node.ros_args, node.param_files) == ('/', False,
                                                                                True, ())
    assert node.restart == RestartPolicy('never', 3, 1.0, 30.0)
    assert (node.stop_timeout, node.kill_timeout) == (5.0, 3.0)


def test_defaults_fill_every_node_and_a_node_key_wins(tmp_path):
    graph = graph_of(tmp_path, talker(name='a'), talker(name='b', group='gs'),
                     defaults={'group': 'uav', 'restart': 'always', 'namespace': 'uav'})
    assert [(n.group, n.restart.policy, n.namespace) for n in graph.nodes] == [
        ('uav', 'always', '/uav'), ('gs', 'always', '/uav')]


def test_an_unknown_field_is_an_error_naming_the_node_and_suggesting_the_key(tmp_path):
    message = error_of(tmp_path, talker(paramfiles=['x.yaml']))
    assert message.endswith("node 'talker': paramfiles: unknown field; did you mean "
                            "'param_files'?")


def test_an_unknown_top_level_field_is_an_error(tmp_path):
    assert 'node: unknown field' in error_of(tmp_path, talker(), node=[])


@pytest.mark.parametrize(('keys', 'expected'), [
    ({'group': 'air'}, "group: 'air' is not one of gs, uav"),
    ({'restart': {'policy': 'sometimes'}}, "restart.policy: 'sometimes' is not one of never, "
                                           'on-failure, always'),
    ({'restart': {'max_restarts': -2}}, 'restart.max_restarts: must be an integer >= 0'),
    ({'restart': {'backof': 1}}, "restart.backof: unknown field; did you mean 'backoff'?"),
    ({'namespace': 'uav/2x'}, "namespace: 'uav/2x' is not a valid namespace"),
    ({'console': 'yes'}, "console: must be true or false, not 'yes'"),
    ({'stop_timeout': 0}, 'stop_timeout: must be a number of seconds >= 0.1, not 0'),
    ({'param_files': 'a.yaml'}, "param_files: must be a list of strings, not 'a.yaml'"),
    ({'parameters': {'rate': None}}, 'parameters.rate: None is not a parameter value'),
    ({'parameters': {'bad-name': 1}}, 'parameters.bad-name: is not a valid parameter name'),
    ({'parameters': {'mixed': [1, 'a']}}, 'parameters.mixed: a list parameter holds one type'),
    ({'env': {'A': True}}, 'env.A: must be a string (or null: unset), not True'),
    ({'log_level': 'loud'}, "log_level: 'loud' is not one of debug, info, warn, error, fatal"),
    ({'command': ['x']}, 'command: give either package + executable or command, not both'),
    ({'nice': 20}, 'nice: must be an integer niceness 0..19, not 20'),
    ({'nice': -1}, 'nice: must be an integer niceness 0..19, not -1'),
])
def test_a_bad_field_is_an_error_naming_the_node_and_the_field(tmp_path, keys, expected):
    message = error_of(tmp_path, talker(**keys))
    assert f"node 'talker': {expected}" in message
    assert message.startswith(str(tmp_path / 'graph.yaml'))


def test_a_node_without_a_name_or_executable_or_group_is_an_error(tmp_path):
    assert 'nodes[0]: name: None is not a valid node name' in error_of(
        tmp_path, {'package': 'demo', 'executable': 'talker', 'group': 'uav'})
    assert "node 'x': executable: missing" in error_of(tmp_path, {'name': 'x', 'group': 'uav'})
    assert "node 'x': executable: missing (package and executable go together)" in error_of(
        tmp_path, {'name': 'x', 'package': 'demo', 'group': 'uav'})
    assert "node 'talker': group: missing: one of gs, uav" in error_of(
        tmp_path, {'name': 'talker', 'package': 'demo', 'executable': 'talker'})


def test_two_nodes_with_one_name_or_two_console_nodes_are_errors(tmp_path):
    assert "node 'talker': name: two nodes have this name" in error_of(tmp_path, talker(),
                                                                       talker())
    assert 'console: only one node may own the terminal, not a, b' in error_of(
        tmp_path, talker(name='a', console=True), talker(name='b', console=True))


def test_reserved_names_are_refused(tmp_path):
    assert "'launch' is reserved" in error_of(tmp_path, talker(name='launch'))


def test_a_plain_command_with_ros_args_false_refuses_ros_only_keys(tmp_path):
    assert "node 'x': remap: needs --ros-args, but ros_args is false" in error_of(
        tmp_path, {'name': 'x', 'command': ['echo'], 'group': 'gs', 'ros_args': False,
                   'remap': {'a': 'b'}})


def test_a_duplicate_yaml_key_and_bad_yaml_are_errors_with_the_line(tmp_path):
    path = tmp_path / 'graph.yaml'
    path.write_text('nodes:\n  - name: a\n    name: b\n')
    with pytest.raises(GraphError, match=r"duplicate key 'name' \(line 3, column 5\)"):
        load_graph(path)
    path.write_text('nodes: [\n')
    with pytest.raises(GraphError, match='not valid YAML'):
        load_graph(path)
    with pytest.raises(GraphError, match='cannot read the graph file'):
        load_graph(tmp_path / 'missing.yaml')


def test_an_empty_graph_is_an_error():
    with pytest.raises(GraphError, match='nodes: must be a non-empty list of nodes'):
        parse_graph({'nodes': []}, Path('g.yaml'))


# -- selection ----------------------------------------------------------------------------


def test_only_keeps_the_group_and_namespace_prefixes_every_node(tmp_path):
    graph = graph_of(tmp_path, talker(name='a', namespace='/uav'),
                     talker(name='b', group='gs', namespace='/gs'), talker(name='c'))
    assert [n.name for n in select_nodes(graph, 'uav')] == ['a', 'c']
    assert [n.fqn for n in select_nodes(graph, None, 'uav2')] == ['/uav2/uav/a', '/uav2/gs/b',
                                                                  '/uav2/c']
    with pytest.raises(GraphError, match="no node is in group 'gs'"):
        select_nodes(graph_of(tmp_path, talker()), 'gs')
    with pytest.raises(GraphError, match="'2x' is not a valid namespace"):
        select_nodes(graph, None, '2x')


def test_an_optional_node_starts_only_when_named_by_with(tmp_path):
    graph = graph_of(tmp_path, talker(name='a'), talker(name='view', optional=True))
    assert [n.name for n in select_nodes(graph)] == ['a']
    assert [n.name for n in select_nodes(graph, include=['view'])] == ['a', 'view']
    with pytest.raises(GraphError, match='--with: a is not an optional node'):
        select_nodes(graph, include=['a'])
    assert 'optional: must be true or false' in error_of(tmp_path, talker(optional='yes'))
    assert 'optional' in error_of(tmp_path, talker(name='a'),
                                  defaults={'optional': True})


# -- substitutions and the ament index ----------------------------------------------------


def test_find_pkg_share_and_env_substitutions_expand(prefix):
    share = Path(prefix['AMENT_PREFIX_PATH'].split(os.pathsep)[1]) / 'share' / 'demo'
    assert substitute('$(find-pkg-share demo)/config/a.yaml', prefix) == f'{share}/config/a.yaml'
    assert substitute('$(env HOME)/x', prefix) == '/home/x/x'
    assert find_package_share('demo', prefix) == share


@pytest.mark.parametrize(('text', 'expected'), [
    ('$(find-pkg-share nope)', "package 'nope' not found in AMENT_PREFIX_PATH"),
    ('$(env NOT_SET)', '$(env NOT_SET): the variable is not set'),
    ('$(find-pkg-prefix demo)', 'unknown substitution $(find-pkg-prefix demo)'),
])
def test_a_bad_substitution_is_an_error_saying_why(prefix, text, expected):
    with pytest.raises(GraphError) as info:
        substitute(text, prefix)
    assert expected in str(info.value)


def test_executables_resolve_like_ros2_run_and_a_missing_one_lists_what_exists(prefix):
    assert find_executable('demo', 'talker', prefix).parts[-3:] == ('lib', 'demo', 'talker')
    with pytest.raises(GraphError, match="no executable 'listener' .*; it has: talker$"):
        find_executable('demo', 'listener', prefix)
    with pytest.raises(GraphError, match='AMENT_PREFIX_PATH is empty'):
        find_executable('demo', 'talker', {})


# -- parameters ---------------------------------------------------------------------------


@pytest.mark.parametrize(('value', 'text'), [
    (True, 'true'), (3, '3'), (0.5, '0.5'), (1e-05, '1e-05'), ('hover', 'hover'),
    ('/a/b.yaml', '/a/b.yaml'), ('true', "'true'"), ('1.5', "'1.5'"), ('', "''"),
    ("it's", "'it''s'"), ([1, 2.5], '[1.0, 2.5]'), (['a', 'on'], "[a, 'on']"), ([], '[]'),
])
def test_parameter_values_render_so_rcl_reads_the_same_type(value, text):
    assert parameter_value(value) == text


def test_parameter_sections_keep_the_source_text_under_a_wildcard_key(tmp_path):
    path = tmp_path / 'p.yaml'
    path.write_text('uav:\n  sim:\n    ros__parameters:\n      a: 1e-3  # s\n      b: {c: 2}\n'
                    '"/**":\n  ros__parameters: {x: [1, 2]}\n')
    sections = read_param_sections(path)
    assert [s.key for s in sections] == ['/uav/sim', '/**']
    assert '      a: 1e-3  # s' in sections[0].text.splitlines()      # verbatim
    for section in sections:
        assert list(yaml.safe_load(section.text)) == ['/**']
    assert yaml.safe_load(sections[0].text)['/**']['ros__parameters']['b'] == {'c': 2}


@pytest.mark.parametrize(('text', 'expected'), [
    ('- a\n', 'a parameter file is a mapping of node names'),
    ('sim:\n  ros__parameters: 3\n', 'p.yaml: sim: ros__parameters must be a mapping'),
    ('sim: 3\n', "'sim' should hold ros__parameters (a node) or nodes"),
    ('sim: {}\n', 'no ros__parameters section'),
])
def test_a_malformed_parameter_file_is_an_error_saying_what_is_wrong(tmp_path, text, expected):
    path = tmp_path / 'p.yaml'
    path.write_text(text)
    with pytest.raises(GraphError) as info:
        read_param_sections(path)
    assert expected in str(info.value)


@pytest.mark.parametrize(('key', 'applies'), [
    ('/**', True), ('sim', True), ('/uav/sim', True), ('/uav2/uav/sim', True),
    ('/uav/*', True), ('/**/sim', True), ('/sim', False), ('other', False), ('/gs/sim', False),
])
def test_a_section_applies_by_name_fully_qualified_name_or_wildcard(key, applies):
    assert section_applies(key, 'sim', ['/uav2/uav/sim', '/uav/sim']) is applies


# -- command lines ------------------------------------------------------------------------


def test_the_command_line_has_name_namespace_files_parameters_overrides_and_remaps(
        tmp_path, prefix):
    graph = graph_of(tmp_path, talker(
        namespace='uav', param_files=['$(find-pkg-share demo)/config/demo.yaml'],
        parameters={'label': 'true', 'nested': {'gain': 2}}, remap={'/uav/imu': '/uav/imu2'},
        args=['--verbose'], log_level='warn', env={'A': 1, 'B': None}))
    override = tmp_path / 'override.yaml'
    override.write_text('talker:\n  ros__parameters:\n    rate: 2.0\n')
    params_dir = tmp_path / 'params'
    params_dir.mkdir()
    overrides = load_overrides(override, graph)
    proc = plan_node(graph.nodes[0], graph, prefix, params_dir, overrides)
    own, extra = params_dir / 'talker.00.params.yaml', params_dir / 'talker.01.override.yaml'
    assert proc.argv == [
        str(find_executable('demo', 'talker', prefix)), '--verbose', '--ros-args',
        '-r', '__node:=talker', '-r', '__ns:=/uav', '--log-level', 'warn',
        '--params-file', str(own), '-p', "label:='true'", '-p', 'nested.gain:=2',
        '--params-file', str(extra), '-r', '/uav/imu:=/uav/imu2']
    assert yaml.safe_load(own.read_text()) == {
        '/**': {'ros__parameters': {'rate': '1e-3', 'label': 'hi'}}}   # PyYAML 1.1 reads a str
    assert '    rate: 1e-3   # s' in own.read_text()         # rcl reads the text: a double
    assert yaml.safe_load(extra.read_text()) == {'/**': {'ros__parameters': {'rate': 2.0}}}
    assert proc.env == {'A': '1', 'B': None}
    assert proc.shell_line().startswith('env -u B A=1 /')


def test_a_parameter_file_without_a_section_for_the_node_is_an_error(tmp_path, prefix):
    path = tmp_path / 'p.yaml'
    path.write_text('someone_else:\n  ros__parameters: {a: 1}\n')
    graph = graph_of(tmp_path, talker(param_files=['p.yaml']))          # relative to the graph
    with pytest.raises(GraphError) as info:
        plan_node(graph.nodes[0], graph, prefix, tmp_path)
    assert (f"node 'talker': param_files[0]: {path} has no section for this node (it has: "
            f"someone_else; expected 'talker', '/talker' or '/**')") in str(info.value)


def test_an_unresolvable_executable_or_package_names_the_node(tmp_path, prefix):
    graph = graph_of(tmp_path, talker(executable='listener'),
                     talker(name='b', package='nope'))
    with pytest.raises(GraphError, match="node 'talker': executable: package 'demo' has no"):
        plan_node(graph.nodes[0], graph, prefix, tmp_path)
    with pytest.raises(GraphError, match="node 'b': executable: package 'nope' not found"):
        plan_node(graph.nodes[1], graph, prefix, tmp_path)


def test_an_override_naming_no_node_is_an_error_and_star_star_applies_to_all(tmp_path, prefix):
    graph = graph_of(tmp_path, talker(namespace='/uav'), talker(name='b'))
    path = tmp_path / 'o.yaml'
    path.write_text('talkr:\n  ros__parameters: {a: 1}\n')
    with pytest.raises(GraphError, match="'talkr' names no node of the graph "
                                         r'\(nodes: talker, b; /\*\* for all\)'):
        load_overrides(path, graph)
    path.write_text('"/**":\n  ros__parameters: {a: 1}\n/uav2/uav/talker:\n'
                    '  ros__parameters: {a: 2}\n')
    plan = build_plan(graph, prefix, tmp_path, params=path, namespace='uav2')
    assert [a for a in plan[0].argv if a.endswith('.yaml')] == [
        str(tmp_path / 'talker.00.override.yaml'), str(tmp_path / 'talker.01.override.yaml')]
    assert [a for a in plan[1].argv if a.endswith('.yaml')] == [
        str(tmp_path / 'b.00.override.yaml')]


def test_record_puts_the_recorder_first_with_the_directory_as_its_last_argument(
        tmp_path, prefix):
    graph = graph_of(tmp_path, talker())
    plan = build_plan(graph, prefix, tmp_path, record='/tmp/bag1')
    assert [p.name for p in plan] == ['recorder', 'talker']
    assert plan[0].argv[1:] == ['-m', 'vaa_ros2cli.bag', 'record', '-a', '-o', '/tmp/bag1']
    assert plan[0].recorder and plan[0].stop_timeout == 15.0
    graph = graph_of(tmp_path, talker(), recorder={'command': ['ros2', 'bag', 'record', '-a',
                                                               '-o'], 'stop_timeout': 30})
    plan = build_plan(graph, prefix, tmp_path, record='b')
    assert (plan[0].argv, plan[0].stop_timeout) == (['ros2', 'bag', 'record', '-a', '-o', 'b'],
                                                    30.0)


def test_nice_reaches_the_node_and_the_recorder_processes(tmp_path, prefix):
    graph = graph_of(tmp_path, talker(nice=10), recorder={'nice': 5})
    plan = build_plan(graph, prefix, tmp_path, record='b')
    assert [(p.name, p.nice) for p in plan] == [('recorder', 5), ('talker', 10)]
    assert build_plan(graph_of(tmp_path, talker()), prefix, tmp_path)[0].nice == 0


def test_namespace_remaps_prefix_the_nodes_own_targets_first_then_every_graph_topic():
    rules = namespace_remaps({'/uav/estimator/state': '/gs/estimator/state', 'rel': 'other'},
                             ['/uav/imu', '/uav/estimator/state'], 'uav2')
    assert rules == [('/uav/estimator/state', '/uav2/gs/estimator/state'), ('rel', 'other'),
                     ('/uav/imu', '/uav2/uav/imu')]


def test_with_namespace_every_graph_topic_is_remapped_on_the_command_line(tmp_path, prefix):
    graph = graph_of(tmp_path, talker(), topics=['/uav/imu'])
    plan = build_plan(graph, prefix, tmp_path, namespace='uav2')
    assert '/uav/imu:=/uav2/uav/imu' in plan[0].argv
    assert not any(':=/uav2' in a for a in build_plan(graph, prefix, tmp_path)[0].argv)


def test_a_topic_that_is_not_an_absolute_name_is_refused_naming_it(tmp_path):
    with pytest.raises(GraphError, match="topics: 'uav/imu' is not an absolute topic name"):
        graph_of(tmp_path, talker(), topics=['uav/imu'])


def test_the_nodes_wait_for_the_recorders_ready_line_unless_it_is_set_empty(tmp_path, prefix):
    plan = build_plan(graph_of(tmp_path, talker()), prefix, tmp_path, record='b')
    assert (plan[0].ready_line, plan[0].ready_timeout) == ('Recording...', 30.0)
    assert plan[1].ready_line == ''                              # nodes: nobody waits on them
    graph = graph_of(tmp_path, talker(), recorder={'ready_line': '', 'ready_timeout': 5})
    assert build_plan(graph, prefix, tmp_path, record='b')[0].ready_line == ''
    graph = graph_of(tmp_path, talker(), recorder={'ready_line': 'up', 'ready_timeout': 5})
    assert (build_plan(graph, prefix, tmp_path, record='b')[0].ready_timeout) == 5.0


def test_a_command_node_runs_its_command_with_ros_args_unless_told_not_to(tmp_path, prefix):
    graph = graph_of(tmp_path,
                     {'name': 'a', 'command': ['python3', '$(env HOME)/a.py'], 'group': 'gs'},
                     {'name': 'b', 'command': ['echo'], 'args': ['hi'], 'ros_args': False,
                      'group': 'gs'})
    a, b = build_plan(graph, prefix, tmp_path)
    assert a.argv == ['python3', '/home/x/a.py', '--ros-args', '-r', '__node:=a', '-r',
                      '__ns:=/']
    assert b.argv == ['echo', 'hi']


# -- restart policy and reports -----------------------------------------------------------


def test_the_restart_policy_decides_by_exit_code_and_count_and_doubles_the_backoff():
    on_failure = RestartPolicy('on-failure', max_restarts=2, backoff=0.5, backoff_max=1.5)
    assert [on_failure.wants_restart(1, n) for n in range(3)] == [True, True, False]
    assert not on_failure.wants_restart(0, 0)
    assert RestartPolicy('always').wants_restart(0, 0)
    assert not RestartPolicy('never').wants_restart(1, 0)
    assert RestartPolicy('always', max_restarts=-1).wants_restart(-9, 1000)
    assert [on_failure.delay(n) for n in range(4)] == [0.5, 1.0, 1.5, 1.5]


def test_an_exit_is_described_by_code_or_signal():
    assert describe_exit(3) == 'exit code 3'
    assert describe_exit(-9) == 'killed by signal 9 (SIGKILL)'


# -- the project's graph and the command line ---------------------------------------------


def test_the_simulation_graph_holds_the_eight_nodes_and_the_optional_viewer():
    graph = load_graph(REPO / 'graphs' / 'sim.yaml')
    assert [(n.name, n.package, n.executable, n.group, n.namespace) for n in graph.nodes] == [
        ('sim', 'vaa_sim', 'sim', 'uav', '/uav'),
        ('radio_link', 'vaa_sim', 'radio_link', 'gs', '/gs'),
        ('mc_quat_pos_control', 'vaa_estimator', 'mc_quat_pos_control', 'uav', '/uav'),
        ('av_estimator', 'vaa_estimator', 'av_estimator', 'uav', '/uav'),
        ('mc_att_vel_controller', 'vaa_controller', 'mc_att_vel_controller', 'uav', '/uav'),
        ('ground_station_fsm', 'ground_station_fsm', 'ground_station_fsm', 'gs', '/gs'),
        ('status_line', 'ground_station_fsm', 'status_line', 'gs', '/gs'),
        ('foxglove_bridge', 'vaa_tools', 'foxglove_bridge', 'gs', '/gs'),
        ('phone_bridge', 'ground_station_fsm', 'phone_bridge', 'gs', '/gs')]
    assert all(n.restart.policy == 'never' for n in graph.nodes)
    assert [n.name for n in graph.nodes if n.console] == ['ground_station_fsm']
    assert [n.name for n in graph.nodes if n.optional] == ['foxglove_bridge']
    assert 'foxglove_bridge' not in [n.name for n in select_nodes(graph)]


@pytest.mark.skipif('vaa_sim' not in os.environ.get('AMENT_PREFIX_PATH', ''),
                    reason='needs the built workspace (source scripts/env.sh)')
def test_the_simulation_graph_resolves_in_the_built_workspace(tmp_path):
    plan = build_plan(load_graph(REPO / 'graphs' / 'sim.yaml'), os.environ, tmp_path)
    assert all(Path(p.argv[0]).is_file() for p in plan)
    assert [(p.name, p.nodes) for p in plan] == [
        ('vehicle', ('sim', 'mc_quat_pos_control', 'av_estimator', 'mc_att_vel_controller')),
        ('radio_link', ()), ('ground_station_fsm', ()), ('status_line', ()),
        ('phone_bridge', ())]
    assert sorted(f.name for f in tmp_path.iterdir()) == [
        'av_estimator.00.params.yaml', 'ground_station_fsm.00.params.yaml',
        'mc_att_vel_controller.00.params.yaml', 'mc_quat_pos_control.00.params.yaml',
        'phone_bridge.00.params.yaml', 'radio_link.00.params.yaml', 'sim.00.params.yaml']


def test_list_prints_the_selected_nodes(capsys, tmp_path):
    path = graph_of(tmp_path, talker(), talker(name='fsm', group='gs', console=True)).path
    assert cli.main([str(path), '--list', '--only', 'gs']) == 0
    lines = capsys.readouterr().out.splitlines()
    assert lines[0].split() == ['NAME', 'GROUP', 'PROCESS', 'NAMESPACE', 'RUNS', 'RESTART']
    assert lines[1].split() == ['fsm', 'gs', '-', '/', 'demo/talker', 'never', 'console']
    assert len(lines) == 2


def test_dry_run_prints_each_command_line(capsys, tmp_path, prefix, monkeypatch):
    monkeypatch.setenv('AMENT_PREFIX_PATH', prefix['AMENT_PREFIX_PATH'])
    monkeypatch.setattr(tempfile, 'tempdir', str(tmp_path))
    path = graph_of(tmp_path, talker(parameters={'rate': 2.0})).path
    assert cli.main([str(path), '--dry-run', '--namespace', 'uav2']) == 0
    out = capsys.readouterr().out.splitlines()
    assert out[0] == '# talker (group uav, namespace /uav2)'
    assert out[1].endswith('/lib/demo/talker --ros-args -r __node:=talker -r __ns:=/uav2 '
                           '-p rate:=2.0')
    assert out[2].startswith(f'# parameter files written to {tmp_path}')


@pytest.mark.parametrize(('args', 'expected'), [
    (['--duration', '0'], '--duration: must be > 0 s, not 0'),
    (['--script', 'x.txt'], '--script: no node of the selection has console: true'),
    (['--params', '/no/such.yaml'], '--params: /no/such.yaml: no such file'),
])
def test_bad_options_are_one_line_errors_with_exit_code_2(capsys, tmp_path, args, expected):
    path = graph_of(tmp_path, talker()).path
    assert cli.main([str(path), *args]) == 2
    assert capsys.readouterr().err.splitlines() == [f'launch.py: error: {expected}']


def test_record_into_an_existing_directory_is_refused(capsys, tmp_path):
    path = graph_of(tmp_path, talker()).path
    assert cli.main([str(path), '--record', str(tmp_path)]) == 2
    assert 'already exists' in capsys.readouterr().err


def test_skip_leaves_out_the_named_node_and_refuses_an_unknown_one(capsys, tmp_path):
    path = graph_of(tmp_path, talker(), talker(name='fsm', group='gs', console=True)).path
    assert cli.main([str(path), '--list', '--skip', 'fsm']) == 0
    out = capsys.readouterr().out
    assert 'talker' in out and 'fsm' not in out
    assert cli.main([str(path), '--list', '--skip', 'nobody']) == 2
    assert 'no node named nobody' in capsys.readouterr().err


# -- process groups -------------------------------------------------------------------------


def grouped(name: str, process: str = 'pair', **keys) -> dict:
    return talker(name=name, process=process, **keys)


@pytest.mark.parametrize(('nodes', 'expected'), [
    ([grouped('a', process='9x')],
     "node 'a': process: '9x' is not a valid process name"),
    ([grouped('a', process='launch')], "node 'a': process: 'launch' is reserved"),
    ([grouped('a', process='b'), talker(name='b')],
     "node 'a': process: 'b' is the name of a node; a process needs a name of its own"),
    ([grouped('a'), grouped('b', group='gs')],
     "node 'b': process: process 'pair' is in group uav (node 'a'), this node in gs"),
    ([grouped('a', console=True), grouped('b')],
     "node 'b': process: process 'pair': the console node 'a' cannot share a process"),
    ([{'name': 'a', 'command': ['x'], 'group': 'uav', 'process': 'pair'}],
     "node 'a': process: only a package + executable node can run in a process group"),
    ([grouped('a', ros_args=False)],
     "node 'a': process: a node with ros_args: false cannot run in a process group"),
    ([grouped('a', args=['--x'])], "node 'a': process: a node with args cannot run"),
    ([grouped('a'), grouped('b', env={'X': '1'})],
     "node 'b': env: differs from node 'a' of process 'pair' (the nodes of one process share"),
    ([grouped('a', restart='always'), grouped('b')], "node 'b': restart: differs from node 'a'"),
    ([grouped('a'), grouped('b', log_level='debug')], "node 'b': log_level: differs from"),
])
def test_a_process_group_that_breaks_a_rule_is_an_error_naming_the_node_and_field(
        tmp_path, nodes, expected):
    assert expected in error_of(tmp_path, *nodes)


def test_process_is_not_a_default_key(tmp_path):
    assert "defaults.process: unknown field" in error_of(tmp_path, talker(),
                                                          defaults={'process': 'pair'})


def test_a_console_node_may_be_alone_in_a_process(tmp_path):
    graph = graph_of(tmp_path, grouped('fsm', console=True, group='gs'))
    assert graph.nodes[0].process == 'pair'


def test_a_process_group_is_one_container_command_with_each_members_own_ros_args(tmp_path,
                                                                                prefix):
    graph = graph_of(tmp_path, grouped('a', namespace='/uav', parameters={'rate': 2.0},
                                       log_level='debug', stop_timeout=2.0),
                     talker(name='alone', group='gs'),
                     grouped('b', namespace='/gs', remap={'/x': '/y'}, log_level='debug',
                             kill_timeout=7.0))
    plan = build_plan(graph, prefix, tmp_path)
    assert [p.name for p in plan] == ['pair', 'alone']    # the group stands where 'a' stands
    pair = plan[0]
    assert pair.nodes == ('a', 'b')
    assert pair.argv[1:] == [
        '-m', 'vaa_launch.ros_container', '--process', 'pair', '--log-level', 'debug',
        '--node', 'a', 'demo', 'talker', '--ros-args', '-r', '__node:=a', '-r', '__ns:=/uav',
        '-p', 'rate:=2.0',
        '--node', 'b', 'demo', 'talker', '--ros-args', '-r', '__node:=b', '-r', '__ns:=/gs',
        '-r', '/x:=/y']
    assert (pair.stop_timeout, pair.kill_timeout) == (5.0, 7.0)   # the largest of the members
    assert (pair.group, pair.namespace) == ('uav', '(several)')
    assert plan[1].argv[0].endswith('/lib/demo/talker') and plan[1].nodes == ()


def test_each_member_gets_its_own_parameter_files_overrides_and_namespace_remaps(tmp_path,
                                                                                 prefix):
    share = '$(find-pkg-share demo)/config/demo.yaml'
    override = tmp_path / 'override.yaml'
    override.write_text('other:\n  ros__parameters:\n    rate: 9.0\n')
    graph = graph_of(tmp_path, grouped('talker', namespace='/uav', param_files=[share]),
                     grouped('other', namespace='/uav', param_files=[share]),
                     topics=['/uav/imu'])
    plan = build_plan(graph, prefix, tmp_path, namespace='uav2', params=override)
    argv = plan[0].argv
    second = argv.index('other')
    mine, theirs = argv[:second], argv[second:]
    assert '__ns:=/uav2/uav' in mine and '__ns:=/uav2/uav' in theirs
    assert '/uav/imu:=/uav2/uav/imu' in mine and '/uav/imu:=/uav2/uav/imu' in theirs
    files = [Path(a).name for a in argv if a.endswith('.yaml')]
    assert files == ['talker.00.params.yaml', 'other.00.params.yaml', 'other.01.override.yaml']
    assert 'rate: 1e-3' in (tmp_path / 'talker.00.params.yaml').read_text()
    assert 'rate: 5.0' in (tmp_path / 'other.00.params.yaml').read_text()


def test_skip_own_process_and_no_process_groups_take_nodes_out_of_their_process(tmp_path,
                                                                               prefix):
    graph = graph_of(tmp_path, grouped('a'), grouped('b'), grouped('c'))
    plan = build_plan(graph, prefix, tmp_path, skip=['a'])
    assert [(p.name, p.nodes) for p in plan] == [('pair', ('b', 'c'))]
    plan = build_plan(graph, prefix, tmp_path, own_process=['b'])
    assert [(p.name, p.nodes) for p in plan] == [('pair', ('a', 'c')), ('b', ())]
    assert '-m' not in plan[1].argv and plan[1].argv[0].endswith('/lib/demo/talker')
    plan = build_plan(graph, prefix, tmp_path, process_groups=False)
    assert [(p.name, p.nodes) for p in plan] == [('a', ()), ('b', ()), ('c', ())]
    with pytest.raises(GraphError, match='--own-process: no node named zed'):
        build_plan(graph, prefix, tmp_path, own_process=['zed'])


def test_a_grouped_node_with_a_missing_executable_names_the_node(tmp_path, prefix):
    graph = graph_of(tmp_path, grouped('a'), grouped('b', executable='nothing'))
    with pytest.raises(GraphError, match="node 'b': executable: package 'demo' has no "
                                         "executable 'nothing'"):
        build_plan(graph, prefix, tmp_path)


def test_list_and_dry_run_show_the_process_groups(capsys, tmp_path, prefix, monkeypatch):
    monkeypatch.setenv('AMENT_PREFIX_PATH', prefix['AMENT_PREFIX_PATH'])
    monkeypatch.setattr(tempfile, 'tempdir', str(tmp_path))
    path = graph_of(tmp_path, grouped('a'), grouped('b'), talker(name='c')).path
    assert cli.main([str(path), '--list']) == 0
    rows = [line.split()[:3] for line in capsys.readouterr().out.splitlines()[1:]]
    assert rows == [['a', 'uav', 'pair'], ['b', 'uav', 'pair'], ['c', 'uav', '-']]
    assert cli.main([str(path), '--list', '--own-process', 'b']) == 0
    rows = [line.split()[:3] for line in capsys.readouterr().out.splitlines()[1:]]
    assert rows == [['a', 'uav', 'pair'], ['b', 'uav', '-'], ['c', 'uav', '-']]
    assert cli.main([str(path), '--list', '--no-process-groups']) == 0
    assert [line.split()[2] for line in capsys.readouterr().out.splitlines()[1:]] == ['-'] * 3
    assert cli.main([str(path), '--dry-run']) == 0
    out = capsys.readouterr().out.splitlines()
    assert out[0] == '# pair (group uav, namespace /, process of 2 nodes: a, b)'
    assert ' -m vaa_launch.ros_container --process pair --node a demo talker --ros-args' in out[1]
    assert out[2] == '# c (group uav, namespace /)'
    assert cli.main([str(path), '--list', '--own-process', 'zed']) == 2
    assert 'launch.py: error: --own-process: no node named zed' in capsys.readouterr().err


def test_the_simulation_graph_runs_the_vehicle_nodes_in_one_process(tmp_path):
    graph = load_graph(REPO / 'graphs' / 'sim.yaml')
    assert {n.name: n.process for n in graph.nodes} == {
        'sim': 'vehicle', 'radio_link': None, 'mc_quat_pos_control': 'vehicle',
        'av_estimator': 'vehicle', 'mc_att_vel_controller': 'vehicle',
        'ground_station_fsm': None, 'status_line': None, 'phone_bridge': None,
        'foxglove_bridge': None}
