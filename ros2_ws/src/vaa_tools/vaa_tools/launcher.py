"""The plain-Python launcher of a node graph: the core of ``scripts/launch.py``.

No ``ros2 launch`` is installed in the pip environment, so this module starts
a graph described by a YAML file (docs/LAUNCH.md has the format): every node
is its own process, started like ``ros2 run`` with ``--ros-args``, unless the
graph puts it in a process group (``process: NAME``): the nodes of a group run
in one ``python -m vaa_common.ros_container`` process, one rclpy context and one
executor, each still with its own ``--ros-args``; the processes'
output is multiplexed with a per-node prefix; a node that dies is reported
with its exit code and last lines and restarted if its policy says so,
otherwise the whole graph is stopped. Stopping sends SIGINT (what Ctrl-C
sends), then SIGTERM, then SIGKILL after timeouts, one node at a time, and
leaves no process behind: each child runs in its own process group and gets
``PR_SET_PDEATHSIG`` so it dies even if the launcher is killed with SIGKILL.

Pure in the project's sense (no rclpy, no message packages): stdlib and
PyYAML only, so the graph parsing and command-line construction are unit
tested without ROS, and the process handling by the tests that start real
processes.

Parameter files are not passed as they are: a file keyed by a bare node name
(``sim: {ros__parameters: ...}``, as this project's config files are) would
not apply to a node in a namespace (rcl matches the key against the fully
qualified name ``/uav/sim``). The launcher picks the sections meant for the
node (``/**``, the node's name or its fully qualified name, wildcards
allowed) and writes each, byte for byte, into a private file keyed ``/**``;
everything on a node's command line is then under one key and the order of
the command line is the order of precedence.
"""

from __future__ import annotations

import argparse
import ctypes
import os
import re
import shlex
import shutil
import signal
import subprocess
import sys
import tempfile
import threading
import time
from collections import deque
from collections.abc import Callable, Collection, Iterable, Mapping, Sequence
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import IO, Any

import yaml

#: Groups of nodes: the ground station and the vehicle (``--only``).
GROUPS = ('gs', 'uav')
#: Restart policies of a node.
RESTART_POLICIES = ('never', 'on-failure', 'always')
#: Log levels accepted by ``--ros-args --log-level``.
LOG_LEVELS = ('debug', 'info', 'warn', 'error', 'fatal')
#: Names that the launcher uses for its own output prefixes.
RESERVED_NAMES = ('launch', 'recorder')
#: Lines of a node's output kept to report it when it dies.
TAIL_LINES = 10
#: Exit codes of the launcher.
EXIT_OK = 0
EXIT_FAILURE = 1
EXIT_USAGE = 2

NODE_KEYS = ('name', 'package', 'executable', 'command', 'args', 'namespace', 'group',
             'param_files', 'parameters', 'remap', 'env', 'restart', 'console', 'ros_args',
             'log_level', 'stop_timeout', 'kill_timeout', 'process', 'nice', 'optional')
ROS_ARGS_KEYS = ('namespace', 'param_files', 'parameters', 'remap', 'log_level')
DEFAULTABLE_KEYS = tuple(k for k in NODE_KEYS
                         if k not in ('name', 'console', 'process', 'optional'))
#: Keys that every node of one process group must give the same value (the process has one).
PROCESS_SHARED_KEYS = ('env', 'restart', 'log_level')
#: The program that runs a process group (docs/LAUNCH.md, "Process groups").
CONTAINER_MODULE = 'vaa_common.ros_container'
GRAPH_KEYS = ('description', 'defaults', 'nodes', 'recorder', 'topics')
RESTART_KEYS = ('policy', 'max_restarts', 'backoff', 'backoff_max')
RECORDER_KEYS = ('command', 'stop_timeout', 'kill_timeout', 'ready_line', 'ready_timeout',
                 'nice')
#: niceness a graph may give a process (``nice`` key): 0 (normal) .. 19 (lowest priority)
NICE_RANGE = (0, 19)

_NAME = re.compile(r'[A-Za-z_][A-Za-z0-9_]*')
_TOPIC = re.compile(r'(/[A-Za-z_][A-Za-z0-9_]*)+')
_SUBSTITUTION = re.compile(r'\$\(([^()]*)\)')
_SAFE_PLAIN = re.compile(r'[A-Za-z_/][A-Za-z0-9_./-]*')
_NOT_PLAIN = frozenset({'true', 'false', 'yes', 'no', 'on', 'off', 'y', 'n', 'null', 'nan',
                        'inf', 'infinity', '~'})
_SI_KERNEL = 0x80          # siginfo si_code of a signal sent by the kernel (the terminal)
_PR_SET_PDEATHSIG = 1
_STOP_SIGNALS = frozenset({signal.SIGINT, signal.SIGTERM, signal.SIGHUP})
_WAIT_SIGNALS = _STOP_SIGNALS | {signal.SIGCHLD}
_COLOURS = (36, 32, 33, 35, 34, 96, 92, 93, 95, 94, 91)


class GraphError(Exception):
    """A graph file, a parameter file or an option is wrong; the message names what and where."""


class _Loader(yaml.SafeLoader):
    """YAML loader for graph and parameter files.

    Like ``SafeLoader``, but a duplicate key is an error (PyYAML silently keeps
    the last one) and ``1e-3`` (an exponent without a dot) is a float, as rcl
    reads it, not a string.
    """

    def construct_mapping(self, node: yaml.MappingNode, deep: bool = False) -> dict:
        """Build a mapping, refusing a key that appears twice."""
        seen = set()
        for key_node, _ in node.value:
            key = self.construct_object(key_node, deep=True)
            if not isinstance(key, str | int | float | bool):
                continue
            if key in seen:
                raise yaml.constructor.ConstructorError(
                    None, None, f'duplicate key {key!r}', key_node.start_mark)
            seen.add(key)
        return super().construct_mapping(node, deep=deep)


_Loader.add_implicit_resolver(
    'tag:yaml.org,2002:float',
    re.compile(r'^[-+]?(?:[0-9]+(?:\.[0-9]*)?|\.[0-9]+)[eE][-+]?[0-9]+$'),
    list('-+0123456789.'))


def _yaml_error(source: str, error: yaml.YAMLError) -> GraphError:
    mark = getattr(error, 'problem_mark', None)
    problem = getattr(error, 'problem', None) or str(error)
    where = f' (line {mark.line + 1}, column {mark.column + 1})' if mark is not None else ''
    return GraphError(f'{source}: not valid YAML: {problem}{where}')


# --------------------------------------------------------------------------------------------
# The graph file


@dataclass(frozen=True)
class RestartPolicy:
    """What to do when a node exits while the graph runs.

    Attributes:
        policy: ``never``, ``on-failure`` (exit code not 0 or killed by a
            signal) or ``always``.
        max_restarts: restarts allowed over the launcher's life; -1 = no limit.
        backoff: seconds before the first restart; doubled for each further one.
        backoff_max: longest wait between restarts, in seconds.
    """

    policy: str = 'never'
    max_restarts: int = 3
    backoff: float = 1.0
    backoff_max: float = 30.0

    def wants_restart(self, returncode: int, restarts_done: int) -> bool:
        """Whether a node that exited with ``returncode`` is started again."""
        if self.policy == 'never' or (self.policy == 'on-failure' and returncode == 0):
            return False
        return self.max_restarts < 0 or restarts_done < self.max_restarts

    def delay(self, restarts_done: int) -> float:
        """Seconds to wait before restart number ``restarts_done + 1``."""
        return min(self.backoff * 2.0 ** restarts_done, self.backoff_max)


@dataclass(frozen=True)
class NodeSpec:
    """One node of a graph file, validated but not yet resolved (paths, executables).

    Attributes mirror the graph file's keys (docs/LAUNCH.md); ``parameters``
    are flattened to dotted names, ``remap`` and ``env`` keep their order.
    """

    name: str
    group: str
    package: str | None = None
    executable: str | None = None
    command: tuple[str, ...] = ()
    args: tuple[str, ...] = ()
    namespace: str = '/'
    param_files: tuple[str, ...] = ()
    parameters: dict[str, Any] = field(default_factory=dict)
    remap: dict[str, str] = field(default_factory=dict)
    env: dict[str, str | None] = field(default_factory=dict)
    restart: RestartPolicy = RestartPolicy()
    console: bool = False
    ros_args: bool = True
    log_level: str | None = None
    stop_timeout: float = 5.0
    kill_timeout: float = 3.0
    process: str | None = None
    nice: int = 0
    optional: bool = False          # started only when named by ``--with``

    @property
    def fqn(self) -> str:
        """The fully qualified node name, ``/namespace/name``."""
        return join_name(self.namespace, self.name)


@dataclass(frozen=True)
class RecorderSpec:
    """How ``--record DIR`` records the graph: the command, DIR appended as its last argument.

    Attributes:
        command: the recorder's command line without DIR; empty = the
            project's ``python -m vaa_tools.cli_bag record -a -o``.
        stop_timeout: seconds the recorder gets after SIGINT to finish its bag.
        kill_timeout: seconds after SIGTERM before SIGKILL.
        ready_line: the nodes start only once a line of the recorder's output
            contains this text (``ros2 bag record`` and ours log
            ``Recording...``), so it listens before the first node starts
            (each topic is still recorded from its discovery on); empty = do
            not wait.
        ready_timeout: seconds to wait for ``ready_line``; then the launch fails.
        nice: niceness 0..19 of the recorder's process (``nice``: lower priority).
    """

    command: tuple[str, ...] = ()
    stop_timeout: float = 15.0
    kill_timeout: float = 5.0
    ready_line: str = 'Recording...'
    ready_timeout: float = 30.0
    nice: int = 0


@dataclass(frozen=True)
class Graph:
    """A parsed graph file."""

    path: Path
    nodes: tuple[NodeSpec, ...]
    description: str = ''
    recorder: RecorderSpec = RecorderSpec()
    #: the absolute topic names the nodes use; ``--namespace NS`` remaps each to /NS/...
    topics: tuple[str, ...] = ()

    @property
    def base_dir(self) -> Path:
        """The folder relative paths of the graph file are relative to."""
        return self.path.resolve().parent


class _Where:
    """Context of a validation message: the file and the node (or top-level field)."""

    def __init__(self, source: str, node: str | None = None) -> None:
        self.source = source
        self.node = node

    def error(self, fld: str, problem: str) -> GraphError:
        node = f"node '{self.node}': " if self.node else ''
        return GraphError(f'{self.source}: {node}{fld}: {problem}')


def _check_keys(data: Mapping, known: Sequence[str], where: _Where, prefix: str = '') -> None:
    import difflib
    for key in data:
        if key not in known:
            close = difflib.get_close_matches(str(key), known, n=1)
            hint = f"; did you mean '{close[0]}'?" if close else f" (known: {', '.join(known)})"
            raise where.error(f'{prefix}{key}', f'unknown field{hint}')


def _string(value: Any, where: _Where, fld: str) -> str:
    if not isinstance(value, str) or not value:
        raise where.error(fld, f'must be a non-empty string, not {value!r}')
    return value


def _strings(value: Any, where: _Where, fld: str) -> tuple[str, ...]:
    if not isinstance(value, list):
        raise where.error(fld, f'must be a list of strings, not {value!r}')
    out = []
    for i, item in enumerate(value):
        if isinstance(item, bool) or not isinstance(item, str | int | float):
            raise where.error(f'{fld}[{i}]', f'must be a string, not {item!r}')
        out.append(str(item))
    return tuple(out)


def _bool(value: Any, where: _Where, fld: str) -> bool:
    if not isinstance(value, bool):
        raise where.error(fld, f'must be true or false, not {value!r}')
    return value


def _seconds(value: Any, where: _Where, fld: str, minimum: float = 0.0) -> float:
    if isinstance(value, bool) or not isinstance(value, int | float) or not value >= minimum \
            or value == float('inf'):
        raise where.error(fld, f'must be a number of seconds >= {minimum:g}, not {value!r}')
    return float(value)


def _nice(value: Any, where: _Where, fld: str) -> int:
    low, high = NICE_RANGE
    if isinstance(value, bool) or not isinstance(value, int) or not low <= value <= high:
        raise where.error(fld, f'must be an integer niceness {low}..{high}, not {value!r}')
    return value


def _mapping(value: Any, where: _Where, fld: str) -> dict:
    if not isinstance(value, dict):
        raise where.error(fld, f'must be a mapping, not {value!r}')
    return value


def normalize_namespace(namespace: str, where: _Where | None = None, fld: str = 'namespace'
                        ) -> str:
    """``uav`` -> ``/uav``; ``/a/b/`` -> ``/a/b``; ``''`` or ``/`` -> ``/``.

    Raises:
        GraphError: a token is not a valid ROS name.
    """
    tokens = [t for t in namespace.strip().split('/') if t]
    for token in tokens:
        if not _NAME.fullmatch(token):
            message = (f'{namespace!r} is not a valid namespace (tokens are letters, digits '
                       f'and _, not starting with a digit)')
            raise where.error(fld, message) if where else GraphError(message)
    return '/' + '/'.join(tokens)


def join_name(namespace: str, name: str) -> str:
    """Fully qualified name of ``name`` in ``namespace``."""
    return f'{namespace.rstrip("/")}/{name}'


def prefix_namespace(namespace: str, prefix: str | None) -> str:
    """``--namespace uav2``: ``/uav`` -> ``/uav2/uav``, ``/`` -> ``/uav2``."""
    if not prefix:
        return namespace
    prefix = normalize_namespace(prefix)
    return prefix if namespace == '/' else prefix.rstrip('/') + namespace


def _flatten(params: Mapping, where: _Where, fld: str, prefix: str = '') -> dict[str, Any]:
    flat: dict[str, Any] = {}
    for key, value in params.items():
        name = f'{prefix}{key}'
        if not isinstance(key, str) or not all(_NAME.fullmatch(t) for t in key.split('.')):
            raise where.error(f'{fld}.{name}', 'is not a valid parameter name')
        if isinstance(value, dict):
            flat.update(_flatten(value, where, fld, name + '.'))
        else:
            parameter_value(value, where, f'{fld}.{name}')      # validates
            flat[name] = value
    return flat


def _restart(value: Any, where: _Where) -> RestartPolicy:
    if isinstance(value, str):
        value = {'policy': value}
    data = _mapping(value, where, 'restart')
    _check_keys(data, RESTART_KEYS, where, 'restart.')
    policy = data.get('policy', 'never')
    if policy not in RESTART_POLICIES:
        raise where.error('restart.policy',
                          f"{policy!r} is not one of {', '.join(RESTART_POLICIES)}")
    max_restarts = data.get('max_restarts', RestartPolicy.max_restarts)
    if isinstance(max_restarts, bool) or not isinstance(max_restarts, int) or max_restarts < -1:
        raise where.error('restart.max_restarts',
                          f'must be an integer >= 0 (or -1: no limit), not {max_restarts!r}')
    backoff = _seconds(data.get('backoff', RestartPolicy.backoff), where, 'restart.backoff')
    backoff_max = _seconds(data.get('backoff_max', max(backoff, RestartPolicy.backoff_max)),
                           where, 'restart.backoff_max', minimum=backoff)
    return RestartPolicy(policy, max_restarts, backoff, backoff_max)


def parse_node(data: Any, defaults: Mapping, where: _Where, index: int) -> NodeSpec:
    """Validate one entry of ``nodes:`` (``defaults`` fill the keys it leaves out).

    Raises:
        GraphError: naming the node (or its index) and the field.
    """
    if not isinstance(data, dict):
        raise GraphError(f'{where.source}: nodes[{index}]: must be a mapping, not {data!r}')
    name = data.get('name')
    if not isinstance(name, str) or not _NAME.fullmatch(name):
        raise GraphError(f'{where.source}: nodes[{index}]: name: {name!r} is not a valid node '
                         f'name (letters, digits and _, not starting with a digit)')
    where = _Where(where.source, name)
    _check_keys(data, NODE_KEYS, where)
    if name in RESERVED_NAMES:
        raise where.error('name', f"'{name}' is reserved for the launcher's own output")
    merged = {**defaults, **data}
    has_package = 'package' in merged or 'executable' in merged
    if has_package and 'command' in merged:
        raise where.error('command', 'give either package + executable or command, not both')
    if not has_package and 'command' not in merged:
        raise where.error('executable', 'missing: give package + executable (or command)')
    kwargs: dict[str, Any] = {}
    if has_package:
        for key in ('package', 'executable'):
            if key not in merged:
                raise where.error(key, 'missing (package and executable go together)')
            kwargs[key] = _string(merged[key], where, key)
    else:
        kwargs['command'] = _strings(merged['command'], where, 'command')
        if not kwargs['command']:
            raise where.error('command', 'must not be empty')
    if 'group' not in merged:
        raise where.error('group', f"missing: one of {', '.join(GROUPS)}")
    if merged['group'] not in GROUPS:
        raise where.error('group', f"{merged['group']!r} is not one of {', '.join(GROUPS)}")
    kwargs['group'] = merged['group']
    if 'args' in merged:
        kwargs['args'] = _strings(merged['args'], where, 'args')
    if 'namespace' in merged:
        kwargs['namespace'] = normalize_namespace(
            _string(merged['namespace'], where, 'namespace'), where)
    if 'param_files' in merged:
        kwargs['param_files'] = _strings(merged['param_files'], where, 'param_files')
    if 'parameters' in merged:
        kwargs['parameters'] = _flatten(_mapping(merged['parameters'], where, 'parameters'),
                                        where, 'parameters')
    if 'remap' in merged:
        remap = _mapping(merged['remap'], where, 'remap')
        kwargs['remap'] = {_string(k, where, 'remap'): _string(v, where, f'remap.{k}')
                           for k, v in remap.items()}
    if 'env' in merged:
        env = {}
        for key, value in _mapping(merged['env'], where, 'env').items():
            if not isinstance(key, str) or not re.fullmatch(r'[A-Za-z_][A-Za-z0-9_]*', key):
                raise where.error('env', f'{key!r} is not a valid environment variable name')
            if isinstance(value, bool) or not (value is None or isinstance(value, str | int
                                                                            | float)):
                raise where.error(f'env.{key}', f'must be a string (or null: unset), not '
                                                f'{value!r}')
            env[key] = None if value is None else str(value)
        kwargs['env'] = env
    if 'restart' in merged:
        kwargs['restart'] = _restart(merged['restart'], where)
    for key in ('console', 'ros_args', 'optional'):
        if key in merged:
            kwargs[key] = _bool(merged[key], where, key)
    if merged.get('log_level') is not None:
        if merged['log_level'] not in LOG_LEVELS:
            raise where.error('log_level', f"{merged['log_level']!r} is not one of "
                                           f"{', '.join(LOG_LEVELS)}")
        kwargs['log_level'] = merged['log_level']
    for key in ('stop_timeout', 'kill_timeout'):
        if key in merged:
            kwargs[key] = _seconds(merged[key], where, key, minimum=0.1)
    if 'nice' in merged:
        kwargs['nice'] = _nice(merged['nice'], where, 'nice')
    if data.get('process') is not None:
        process = data['process']
        if not isinstance(process, str) or not _NAME.fullmatch(process):
            raise where.error('process', f'{process!r} is not a valid process name (letters, '
                                         f'digits and _, not starting with a digit)')
        if process in RESERVED_NAMES:
            raise where.error('process', f"'{process}' is reserved for the launcher's own "
                                         f'output')
        if not has_package:
            raise where.error('process', 'only a package + executable node can run in a '
                                         'process group, not a command')
        if not kwargs.get('ros_args', True):
            raise where.error('process', 'a node with ros_args: false cannot run in a process '
                                         'group')
        if kwargs.get('args'):
            raise where.error('process', 'a node with args cannot run in a process group (the '
                                         'group builds the node class; args reach only main)')
        kwargs['process'] = process
    if not kwargs.get('ros_args', True):
        # A plain command takes no --ros-args: refuse what would need them; defaults of
        # those keys do not apply to it.
        for key in ROS_ARGS_KEYS:
            if key in data:
                raise where.error(key, 'needs --ros-args, but ros_args is false')
            kwargs.pop(key, None)
    return NodeSpec(name=name, **kwargs)


def parse_graph(data: Any, path: Path) -> Graph:
    """Validate the content of a graph file (already loaded from YAML).

    Raises:
        GraphError: the first problem found, naming the node and field.
    """
    source = str(path)
    top = _Where(source)
    if not isinstance(data, dict):
        raise GraphError(f'{source}: must be a mapping with a nodes: list')
    _check_keys(data, GRAPH_KEYS, top)
    description = data.get('description', '') or ''
    if not isinstance(description, str):
        raise top.error('description', 'must be a string')
    defaults = _mapping(data.get('defaults') or {}, top, 'defaults')
    _check_keys(defaults, DEFAULTABLE_KEYS, top, 'defaults.')
    nodes_data = data.get('nodes')
    if not isinstance(nodes_data, list) or not nodes_data:
        raise top.error('nodes', 'must be a non-empty list of nodes')
    nodes: list[NodeSpec] = []
    for index, entry in enumerate(nodes_data):
        node = parse_node(entry, defaults, top, index)
        if any(n.name == node.name for n in nodes):
            raise _Where(source, node.name).error('name', 'two nodes have this name')
        nodes.append(node)
    consoles = [n.name for n in nodes if n.console]
    if len(consoles) > 1:
        raise top.error('console', f"only one node may own the terminal, not "
                                   f"{', '.join(consoles)}")
    _check_processes(nodes, source)
    recorder = RecorderSpec()
    if data.get('recorder') is not None:
        rec = _mapping(data['recorder'], top, 'recorder')
        _check_keys(rec, RECORDER_KEYS, top, 'recorder.')
        kwargs: dict[str, Any] = {}
        if 'command' in rec:
            kwargs['command'] = _strings(rec['command'], top, 'recorder.command')
        for key in ('stop_timeout', 'kill_timeout', 'ready_timeout'):
            if key in rec:
                kwargs[key] = _seconds(rec[key], top, f'recorder.{key}', minimum=0.1)
        if 'nice' in rec:
            kwargs['nice'] = _nice(rec['nice'], top, 'recorder.nice')
        if 'ready_line' in rec:
            line = rec['ready_line']
            if line is not None and not isinstance(line, str):
                raise top.error('recorder.ready_line', f'must be a string, not {line!r}')
            kwargs['ready_line'] = line or ''
        recorder = RecorderSpec(**kwargs)
    topics = _strings(data['topics'], top, 'topics') if data.get('topics') is not None else ()
    for topic in topics:
        if not _TOPIC.fullmatch(topic):
            raise top.error('topics', f'{topic!r} is not an absolute topic name (/a/b_c)')
    return Graph(path=path, nodes=tuple(nodes), description=description, recorder=recorder,
                 topics=topics)


def _check_processes(nodes: Sequence[NodeSpec], source: str) -> None:
    """Check the rules of process groups (docs/LAUNCH.md, "Process groups").

    A name of its own, one group, no console node among others, and one
    ``env``, ``restart`` and ``log_level`` per process.

    Raises:
        GraphError: naming the node and the field.
    """
    names = {n.name for n in nodes}
    first: dict[str, NodeSpec] = {}
    for node in nodes:
        if node.process is None:
            continue
        where = _Where(source, node.name)
        if node.process in names:
            raise where.error('process', f"'{node.process}' is the name of a node; a process "
                                         f'needs a name of its own')
        lead = first.setdefault(node.process, node)
        if lead is node:
            continue
        if node.group != lead.group:
            raise where.error('process', f"process '{node.process}' is in group {lead.group} "
                                         f"(node '{lead.name}'), this node in {node.group}: "
                                         f'the nodes of one process share a group')
        if node.console or lead.console:
            console = node.name if node.console else lead.name
            raise where.error('process', f"process '{node.process}': the console node "
                                         f"'{console}' cannot share a process with others")
        for key in PROCESS_SHARED_KEYS:
            if getattr(node, key) != getattr(lead, key):
                raise where.error(key, f"differs from node '{lead.name}' of process "
                                       f"'{node.process}' (the nodes of one process share it)")


def load_graph(path: str | Path) -> Graph:
    """Read and validate a graph file.

    Raises:
        GraphError: the file is missing, not YAML, or not a valid graph.
    """
    path = Path(path)
    try:
        text = path.read_text(encoding='utf-8')
    except OSError as error:
        raise GraphError(f'{path}: cannot read the graph file: {error.strerror}') from None
    try:
        data = yaml.load(text, Loader=_Loader)
    except yaml.YAMLError as error:
        raise _yaml_error(str(path), error) from None
    return parse_graph(data, path)


def select_nodes(graph: Graph, only: str | None = None, namespace: str | None = None,
                 include: Collection[str] = ()) -> list[NodeSpec]:
    """The nodes ``--only GROUP`` keeps, their namespaces prefixed by ``--namespace``.

    An ``optional: true`` node is kept only when ``include`` (``--with``) names it.

    Raises:
        GraphError: no node of the graph is in ``only``; ``include`` names a node
            that is not an optional node of the graph.
    """
    if only is not None and only not in GROUPS:
        raise GraphError(f"--only: {only!r} is not one of {', '.join(GROUPS)}")
    optional = {n.name for n in graph.nodes if n.optional}
    unknown = sorted(set(include) - optional)
    if unknown:
        raise GraphError(f"--with: {', '.join(unknown)} is not an optional node of "
                         f"{graph.path} (optional: {', '.join(sorted(optional)) or 'none'})")
    nodes = [n for n in graph.nodes if (only is None or n.group == only)
             and (not n.optional or n.name in include)]
    if not nodes:
        raise GraphError(f"{graph.path}: no node is in group '{only}'")
    if namespace:
        namespace = normalize_namespace(namespace, fld='--namespace')
        nodes = [replace(n, namespace=prefix_namespace(n.namespace, namespace)) for n in nodes]
    return nodes


# --------------------------------------------------------------------------------------------
# Substitutions and the ament index


def ament_prefixes(env: Mapping[str, str]) -> list[Path]:
    """The install prefixes of ``AMENT_PREFIX_PATH``, in order."""
    return [Path(p) for p in env.get('AMENT_PREFIX_PATH', '').split(os.pathsep) if p]


def find_package_prefix(package: str, env: Mapping[str, str]) -> Path:
    """The prefix that holds ``package`` (its ament index marker), like ``ros2 pkg prefix``.

    Raises:
        GraphError: no prefix of ``AMENT_PREFIX_PATH`` has the package.
    """
    prefixes = ament_prefixes(env)
    for prefix in prefixes:
        if (prefix / 'share' / 'ament_index' / 'resource_index' / 'packages' / package
                ).is_file():
            return prefix
    if not prefixes:
        raise GraphError(f"package '{package}' not found: AMENT_PREFIX_PATH is empty "
                         f'(source scripts/env.sh)')
    raise GraphError(f"package '{package}' not found in AMENT_PREFIX_PATH")


def find_package_share(package: str, env: Mapping[str, str]) -> Path:
    """``$(find-pkg-share package)``: ``<prefix>/share/<package>``."""
    return find_package_prefix(package, env) / 'share' / package


def find_executable(package: str, executable: str, env: Mapping[str, str]) -> Path:
    """The file ``ros2 run package executable`` runs: ``<prefix>/lib/<package>/<executable>``.

    Raises:
        GraphError: the package or the executable is not there; names those that are.
    """
    folder = find_package_prefix(package, env) / 'lib' / package
    path = folder / executable
    if path.is_file() and os.access(path, os.X_OK):
        return path
    found = sorted(p.name for p in folder.iterdir()
                   if p.is_file() and os.access(p, os.X_OK)) if folder.is_dir() else []
    have = f"; it has: {', '.join(found)}" if found else '; it has no executables'
    raise GraphError(f"package '{package}' has no executable '{executable}' in {folder}{have}")


def substitute(text: str, env: Mapping[str, str]) -> str:
    """Expand ``$(find-pkg-share PKG)`` and ``$(env NAME)`` in ``text``.

    Raises:
        GraphError: an unknown substitution, an unknown package or an unset variable.
    """
    def expand(match: re.Match) -> str:
        words = match.group(1).split()
        if len(words) == 2 and words[0] == 'find-pkg-share':
            return str(find_package_share(words[1], env))
        if len(words) == 2 and words[0] == 'env':
            if words[1] not in env:
                raise GraphError(f'$(env {words[1]}): the variable is not set')
            return env[words[1]]
        raise GraphError(f'unknown substitution $({match.group(1)}) '
                         f'(known: $(find-pkg-share PKG), $(env NAME))')
    return _SUBSTITUTION.sub(expand, text)


# --------------------------------------------------------------------------------------------
# Parameters


def parameter_value(value: Any, where: _Where | None = None, fld: str = 'parameter') -> str:
    """A value as ``-p name:=VALUE`` text that rcl reads back with the same type.

    Strings are quoted when rcl would otherwise read them as another type
    (``'true'``, ``'1.5'``, ``''``). Lists must hold one scalar type.

    Raises:
        GraphError: ``None``, a mapping inside a list, or a list of mixed types.
    """
    def fail(problem: str) -> GraphError:
        return where.error(fld, problem) if where else GraphError(f'{fld}: {problem}')

    def scalar(item: Any) -> str:
        if isinstance(item, bool):
            return 'true' if item else 'false'
        if isinstance(item, int):
            return str(item)
        if isinstance(item, float):
            return repr(item)
        if isinstance(item, str):
            if _SAFE_PLAIN.fullmatch(item) and item.lower() not in _NOT_PLAIN:
                return item
            return "'" + item.replace("'", "''") + "'"
        raise fail(f'{item!r} is not a parameter value (bool, integer, float, string or a '
                   f'list of one of them)')

    if isinstance(value, list):
        kinds = {bool if isinstance(v, bool) else type(v) for v in value}
        if len(kinds) > 1 and kinds != {int, float}:
            raise fail(f'a list parameter holds one type, not {value!r}')
        if float in kinds:
            value = [float(v) for v in value]
        return '[' + ', '.join(scalar(v) for v in value) + ']'
    return scalar(value)


@dataclass(frozen=True)
class ParamSection:
    """One node section of a parameter file.

    Attributes:
        source: the file.
        key: the section's node key, nested namespaces joined (``/**``,
            ``sim``, ``/uav/sim``).
        text: a parameter file with only this section, keyed ``/**``; the
            parameters' text is copied verbatim from the source.
    """

    source: Path
    key: str
    text: str


def _name_matches(pattern: list[str], tokens: list[str]) -> bool:
    if not pattern:
        return not tokens
    head, rest = pattern[0], pattern[1:]
    if head == '**':
        return any(_name_matches(rest, tokens[i:]) for i in range(len(tokens) + 1))
    if not tokens:
        return False
    return (head == '*' or head == tokens[0]) and _name_matches(rest, tokens[1:])


def section_applies(key: str, name: str, fqns: Iterable[str]) -> bool:
    """Whether a parameter file section ``key`` is meant for the node.

    ``key`` is ``/**``, a bare node name (any namespace) or a fully qualified
    name; ``*`` matches one name token and ``**`` any number, as in rcl.
    ``fqns`` are the node's fully qualified names (with and without the
    ``--namespace`` prefix).
    """
    if '/' not in key:
        return key in (name, '*', '**')
    pattern = [t for t in key.split('/') if t]
    return any(_name_matches(pattern, [t for t in fqn.split('/') if t]) for fqn in fqns)


def read_param_sections(path: Path) -> list[ParamSection]:
    """Split a ``node: {ros__parameters: {...}}`` file into its node sections.

    Raises:
        GraphError: the file is missing, not YAML, or not shaped like a
            ROS 2 parameter file.
    """
    try:
        text = path.read_text(encoding='utf-8')
    except OSError as error:
        raise GraphError(f'{path}: cannot read the parameter file: {error.strerror}') from None
    try:
        root = yaml.compose(text, Loader=_Loader)
        data = yaml.load(text, Loader=_Loader)
    except yaml.YAMLError as error:
        raise _yaml_error(str(path), error) from None
    if not isinstance(data, dict) or not isinstance(root, yaml.MappingNode):
        raise GraphError(f'{path}: a parameter file is a mapping of node names to '
                         f'{{ros__parameters: {{...}}}}')
    sections: list[ParamSection] = []

    def walk(node: yaml.MappingNode, value: dict, prefix: str) -> None:
        if len(node.value) != len(value):
            raise GraphError(f'{path}: YAML merge keys (<<) are not supported in a parameter '
                             f'file')
        for (key_node, value_node), (key, sub) in zip(node.value, value.items(), strict=True):
            key = str(key)
            if key == 'ros__parameters':
                if not isinstance(sub, dict):
                    raise GraphError(f'{path}: {prefix or "/"}: ros__parameters must be a '
                                     f'mapping')
                column = key_node.start_mark.column
                body = text[key_node.end_mark.index:value_node.end_mark.index].rstrip()
                section = '"/**":\n' + ' ' * max(column, 1) + 'ros__parameters' + body + '\n'
                try:
                    same = yaml.load(section, Loader=_Loader) == {'/**': {key: sub}}
                except yaml.YAMLError:
                    same = False
                if not same:     # aliases or an unusual layout: write the values instead
                    section = yaml.safe_dump({'/**': {key: sub}}, default_flow_style=False,
                                             sort_keys=False)
                sections.append(ParamSection(path, prefix or '/', section))
            elif isinstance(sub, dict) and isinstance(value_node, yaml.MappingNode):
                joined = key if not prefix else '/' + prefix.strip('/') + '/' + key.strip('/')
                walk(value_node, sub, joined)
            else:
                raise GraphError(f"{path}: '{key}' should hold ros__parameters (a node) or "
                                 f'nodes (a namespace), not {sub!r}')

    walk(root, data, '')
    if not sections:
        raise GraphError(f'{path}: no ros__parameters section')
    return sections


# --------------------------------------------------------------------------------------------
# The plan: what to run


@dataclass
class Process:
    """One process of a launch plan, fully resolved.

    Attributes:
        name: the node name, or the process group's name (the output prefix).
        argv: the command line.
        env: changes to the launcher's environment (``None`` = unset).
        group: ``gs`` or ``uav`` ('' for the recorder).
        namespace: the node's namespace.
        console: owns the terminal (stdin and stdout are the launcher's).
        recorder: the ``--record`` bag recorder (started first, stopped last).
        restart: the restart policy.
        stop_timeout: seconds after SIGINT before SIGTERM.
        kill_timeout: seconds after SIGTERM before SIGKILL.
        ready_line: the processes after this one start only once a line of
            its output contains this text ('' = at once).
        ready_timeout: seconds to wait for ``ready_line`` before the launch fails.
        nodes: the nodes of a process group (``vaa_common.ros_container``); () for a
            process of one node.
    """

    name: str
    argv: list[str]
    env: dict[str, str | None] = field(default_factory=dict)
    group: str = ''
    namespace: str = '/'
    console: bool = False
    recorder: bool = False
    restart: RestartPolicy = RestartPolicy()
    stop_timeout: float = 5.0
    kill_timeout: float = 3.0
    nice: int = 0
    ready_line: str = ''
    ready_timeout: float = 0.0
    nodes: tuple[str, ...] = ()

    def shell_line(self) -> str:
        """The command line as a shell would take it (``K=V cmd args``)."""
        assignments = [f'{k}={shlex.quote(v)}' for k, v in self.env.items() if v is not None]
        unset = [f'-u {k}' for k, v in self.env.items() if v is None]
        head = ['env', *unset] if unset else []
        return ' '.join([*head, *assignments, shlex.join(self.argv)])


def load_overrides(path: str | Path, graph: Graph, namespace: str | None = None
                   ) -> list[ParamSection]:
    """Read ``--params FILE``: sections for nodes of the graph (by name or fqn) or ``/**``.

    ``namespace`` is the ``--namespace`` prefix: fully qualified keys may
    include it or not.

    Raises:
        GraphError: the file is not a parameter file, or a section names no node.
    """
    sections = read_param_sections(Path(path))
    for section in sections:
        if not any(section_applies(section.key, n.name, [
                n.fqn, join_name(prefix_namespace(n.namespace, namespace), n.name)])
                for n in graph.nodes):
            names = ', '.join(n.name for n in graph.nodes)
            raise GraphError(f"--params {path}: '{section.key}' names no node of the graph "
                             f'(nodes: {names}; /** for all)')
    return sections


def _write_sections(sections: list[ParamSection], spec: NodeSpec, label: str, params_dir: Path,
                    start: int) -> list[Path]:
    paths = []
    for i, section in enumerate(sections, start):
        path = params_dir / f'{spec.name}.{i:02d}.{label}.yaml'
        path.write_text(f'# Written by scripts/launch.py for node {spec.fqn}: section '
                        f"'{section.key}' of {section.source}\n" + section.text, encoding='utf-8')
        paths.append(path)
    return paths


def namespace_remaps(remap: Mapping[str, str], topics: Sequence[str], prefix: str
                     ) -> list[tuple[str, str]]:
    """The remap rules that move a node's absolute topics under ``prefix`` (``--namespace``).

    The node's own rules come first, their absolute targets prefixed
    (``/uav/estimator/state:=/gs/estimator/state`` becomes ``...:=/uav2/gs/...``);
    then one rule per graph topic that no own rule already renames (rcl uses the
    first rule that matches a name).
    """
    prefix = normalize_namespace(prefix, fld='--namespace').rstrip('/')
    rules = [(source, prefix + target if target.startswith('/') else target)
             for source, target in remap.items()]
    rules += [(topic, prefix + topic) for topic in topics if topic not in remap]
    return rules


def plan_node(spec: NodeSpec, graph: Graph, env: Mapping[str, str], params_dir: Path,
              overrides: Sequence[ParamSection] = (), original_namespace: str | None = None,
              topic_prefix: str | None = None) -> Process:
    """Resolve one node into its command line (and write its parameter files to ``params_dir``).

    Command line: ``EXE [args] --ros-args -r __node:=NAME -r __ns:=NS
    [--log-level L] --params-file F... -p k:=v... [--params-file OVERRIDE...]
    -r from:=to...``, where the files are the node's sections of its
    ``param_files`` and of the ``--params`` file, in that order. With
    ``topic_prefix`` (``--namespace``) the remaps are :func:`namespace_remaps`.

    Raises:
        GraphError: naming the node and the field that cannot be resolved.
    """
    where = _Where(str(graph.path), spec.name)

    def sub(text: str, fld: str) -> str:
        try:
            return substitute(text, env)
        except GraphError as error:
            raise where.error(fld, str(error)) from None

    if spec.command:
        argv = [sub(a, f'command[{i}]') for i, a in enumerate(spec.command)]
    else:
        try:
            argv = [str(find_executable(spec.package or '', spec.executable or '', env))]
        except GraphError as error:
            raise where.error('executable', str(error)) from None
    argv += [sub(a, f'args[{i}]') for i, a in enumerate(spec.args)]
    argv += _ros_arguments(spec, graph, params_dir, overrides, original_namespace,
                           topic_prefix, where, sub, log_level=True)
    node_env = {k: (None if v is None else sub(v, f'env.{k}')) for k, v in spec.env.items()}
    return Process(name=spec.name, argv=argv, env=node_env, group=spec.group,
                   namespace=spec.namespace, console=spec.console, restart=spec.restart,
                   stop_timeout=spec.stop_timeout, kill_timeout=spec.kill_timeout,
                   nice=spec.nice)


def _ros_arguments(spec: NodeSpec, graph: Graph, params_dir: Path,
                   overrides: Sequence[ParamSection], original_namespace: str | None,
                   topic_prefix: str | None, where: _Where, sub: Callable[[str, str], str],
                   log_level: bool) -> list[str]:
    """The node's ``--ros-args ...`` (empty with ``ros_args: false``); see :func:`plan_node`."""
    argv: list[str] = []
    if spec.ros_args:
        fqns = [spec.fqn] + ([join_name(original_namespace, spec.name)]
                             if original_namespace else [])
        own: list[ParamSection] = []
        for i, raw in enumerate(spec.param_files):
            path = Path(sub(raw, f'param_files[{i}]'))
            if not path.is_absolute():
                path = graph.base_dir / path
            try:
                sections = read_param_sections(path)
            except GraphError as error:
                raise where.error(f'param_files[{i}]', str(error)) from None
            mine = [s for s in sections if section_applies(s.key, spec.name, fqns)]
            if not mine:
                keys = ', '.join(s.key for s in sections)
                raise where.error(f'param_files[{i}]', f'{path} has no section for this node '
                                  f"(it has: {keys}; expected '{spec.name}', '{spec.fqn}' "
                                  f"or '/**')")
            own += mine
        extra = [s for s in overrides if section_applies(s.key, spec.name, fqns)]
        argv += ['--ros-args', '-r', f'__node:={spec.name}', '-r', f'__ns:={spec.namespace}']
        if spec.log_level and log_level:
            argv += ['--log-level', spec.log_level]
        for path in _write_sections(own, spec, 'params', params_dir, 0):
            argv += ['--params-file', str(path)]
        for name, value in spec.parameters.items():
            if isinstance(value, str):
                value = sub(value, f'parameters.{name}')
            argv += ['-p', f'{name}:={parameter_value(value, where, f"parameters.{name}")}']
        for path in _write_sections(extra, spec, 'override', params_dir, len(own)):
            argv += ['--params-file', str(path)]
        rules = (namespace_remaps(spec.remap, graph.topics, topic_prefix) if topic_prefix
                 else list(spec.remap.items()))
        for source, target in rules:
            argv += ['-r', f'{source}:={target}']
    return argv


def plan_process(name: str, specs: Sequence[NodeSpec], graph: Graph, env: Mapping[str, str],
                 params_dir: Path, overrides: Sequence[ParamSection] = (),
                 original_namespaces: Mapping[str, str] | None = None,
                 topic_prefix: str | None = None, python: str = sys.executable) -> Process:
    """One process group: ``python -m vaa_common.ros_container`` with every member's arguments.

    Command line: ``PYTHON -m vaa_common.ros_container --process NAME [--log-level L]
    --node NODE PACKAGE EXECUTABLE --ros-args ...`` once per member, in graph
    order; each member's ``--ros-args`` are those :func:`plan_node` gives it
    (``--log-level``, shared by the process, is global instead). The
    process's ``env``, ``restart`` and ``log_level`` are the members' (they
    agree, :func:`parse_graph` checked); its ``stop_timeout`` and
    ``kill_timeout`` are the largest of the members'.

    Raises:
        GraphError: naming the node and the field that cannot be resolved.
    """
    lead = specs[0]
    argv = [python, '-m', CONTAINER_MODULE, '--process', name]
    if lead.log_level:
        argv += ['--log-level', lead.log_level]
    for spec in specs:
        where = _Where(str(graph.path), spec.name)

        def sub(text: str, fld: str, where: _Where = where) -> str:
            try:
                return substitute(text, env)
            except GraphError as error:
                raise where.error(fld, str(error)) from None

        try:
            find_executable(spec.package or '', spec.executable or '', env)
        except GraphError as error:
            raise where.error('executable', str(error)) from None
        original = (original_namespaces or {}).get(spec.name)
        argv += ['--node', spec.name, spec.package or '', spec.executable or '']
        argv += _ros_arguments(spec, graph, params_dir, overrides, original, topic_prefix,
                               where, sub, log_level=False)
    lead_where = _Where(str(graph.path), lead.name)
    node_env = {}
    for k, v in lead.env.items():
        try:
            node_env[k] = None if v is None else substitute(v, env)
        except GraphError as error:
            raise lead_where.error(f'env.{k}', str(error)) from None
    namespaces = {s.namespace for s in specs}
    return Process(name=name, argv=argv, env=node_env, group=lead.group,
                   namespace=lead.namespace if len(namespaces) == 1 else '(several)',
                   console=any(s.console for s in specs), restart=lead.restart,
                   stop_timeout=max(s.stop_timeout for s in specs),
                   kill_timeout=max(s.kill_timeout for s in specs),
                   nice=min(s.nice for s in specs),
                   nodes=tuple(s.name for s in specs))


def process_names(nodes: Sequence[NodeSpec], own_process: Iterable[str] = (),
                  groups: bool = True) -> dict[str, str | None]:
    """The process group each node runs in (``None``: a process of its own).

    ``own_process`` (``--own-process``) takes nodes out of their groups;
    ``groups=False`` (``--no-process-groups``) takes every node out.
    """
    alone = set(own_process)
    return {n.name: (n.process if groups and n.name not in alone else None) for n in nodes}


def plan_recorder(graph: Graph, directory: str | Path, env: Mapping[str, str]) -> Process:
    """The ``--record DIR`` process: the graph's recorder command (or the project's), then DIR.

    Raises:
        GraphError: an unknown substitution in ``recorder.command``.
    """
    command = [substitute(a, env) for a in graph.recorder.command] or [
        sys.executable, '-m', 'vaa_tools.cli_bag', 'record', '-a', '-o']
    return Process(name='recorder', argv=[*command, str(directory)], recorder=True,
                   stop_timeout=graph.recorder.stop_timeout,
                   kill_timeout=graph.recorder.kill_timeout, nice=graph.recorder.nice,
                   ready_line=graph.recorder.ready_line,
                   ready_timeout=graph.recorder.ready_timeout)


def build_plan(graph: Graph, env: Mapping[str, str], params_dir: Path, *,
               only: str | None = None, namespace: str | None = None,
               params: str | Path | None = None, record: str | Path | None = None,
               skip: Sequence[str] = (), own_process: Sequence[str] = (),
               process_groups: bool = True, include: Collection[str] = ()) -> list[Process]:
    """Every process to start, in order: the recorder (with ``record``), then the nodes.

    A process group starts where its first (selected, not skipped) node stands
    in the graph; ``own_process`` and ``process_groups`` as in :func:`process_names`.

    Raises:
        GraphError: anything that cannot be resolved, before anything starts.
    """
    unknown = sorted(set(own_process) - {n.name for n in graph.nodes})
    if unknown:
        raise GraphError(f"--own-process: no node named {', '.join(unknown)} in {graph.path}")
    overrides = load_overrides(params, graph, namespace) if params else []
    originals = {n.name: n.namespace for n in graph.nodes}
    selected = [s for s in select_nodes(graph, only, namespace, include)
                if s.name not in skip]
    groups = process_names(selected, own_process, process_groups)
    plan: list[Process] = []
    done: set[str] = set()
    for spec in selected:
        group = groups[spec.name]
        if group is None:
            plan.append(plan_node(spec, graph, env, params_dir, overrides,
                                  originals[spec.name] if namespace else None,
                                  namespace or None))
        elif group not in done:
            done.add(group)
            members = [s for s in selected if groups[s.name] == group]
            plan.append(plan_process(group, members, graph, env, params_dir, overrides,
                                     originals if namespace else None, namespace or None))
    if record is not None:
        plan.insert(0, plan_recorder(graph, record, env))
    return plan


# --------------------------------------------------------------------------------------------
# Running the plan


class Output:
    """Writes the children's lines with an aligned ``[name]`` prefix (coloured on request).

    Thread-safe: the reader threads of every child write through it.
    """

    def __init__(self, names: Sequence[str], colour: bool, out: IO[bytes] | None = None,
                 err: IO[bytes] | None = None) -> None:
        """Prepare the prefixes of ``names`` (and of ``launch``)."""
        self.out = out if out is not None else sys.stdout.buffer
        self.err = err if err is not None else sys.stderr.buffer
        width = max(len(n) for n in [*names, 'launch']) + 2
        self.prefixes: dict[str, str] = {}
        for i, name in enumerate(['launch', *names]):
            tag = f'[{name}]'
            padding = ' ' * (width - len(tag) + 1)
            if colour:
                code = '1' if name == 'launch' else str(_COLOURS[(i - 1) % len(_COLOURS)])
                tag = f'\x1b[{code}m{tag}\x1b[0m'
            self.prefixes[name] = tag + padding
        self.lock = threading.Lock()
        self.broken: set[int] = set()

    def _write(self, stream: IO[bytes], text: str) -> None:
        with self.lock:
            if id(stream) in self.broken:
                return
            try:
                stream.write(text.encode('utf-8', 'replace'))
                stream.flush()
            except (OSError, ValueError):       # closed pipe or terminal: stop writing there
                self.broken.add(id(stream))

    def node_line(self, name: str, text: str, stderr: bool = False) -> None:
        """One line of a child's stdout (or stderr), prefixed."""
        self._write(self.err if stderr else self.out, f'{self.prefixes[name]}{text}\n')

    def launch(self, text: str) -> None:
        """One message of the launcher itself (to stderr)."""
        self._write(self.err, f"{self.prefixes['launch']}{text}\n")


def describe_exit(returncode: int) -> str:
    """``exit code 3`` or ``killed by signal 9 (SIGKILL)``."""
    if returncode >= 0:
        return f'exit code {returncode}'
    try:
        name = signal.Signals(-returncode).name
    except ValueError:
        name = 'unknown'
    return f'killed by signal {-returncode} ({name})'


def _load_prctl() -> Callable[..., int] | None:
    if not sys.platform.startswith('linux'):
        return None
    try:
        return ctypes.CDLL(None, use_errno=True).prctl
    except (OSError, AttributeError):
        return None


def _child_setup(parent: int, own_group: bool, prctl: Callable[..., int] | None,
                 nice: int = 0) -> Callable[[], None]:
    """Code run in the child between fork and exec."""
    def setup() -> None:
        if own_group:
            os.setpgid(0, 0)
        if nice:
            os.nice(nice)                   # lower priority needs no privilege
        signal.pthread_sigmask(signal.SIG_SETMASK, ())      # the launcher blocks some
        # A launcher started in the background by a non-interactive shell inherits
        # SIGINT ignored, and so would every node (Python then installs no
        # KeyboardInterrupt): the stop sequence relies on SIGINT, so restore it.
        for sig in _STOP_SIGNALS:
            signal.signal(sig, signal.SIG_DFL)
        if prctl is not None:
            prctl(_PR_SET_PDEATHSIG, int(signal.SIGKILL), 0, 0, 0)
            if os.getppid() != parent:       # the launcher died before prctl took effect
                os._exit(1)
    return setup


class Child:
    """Run-time state of one process of the plan."""

    def __init__(self, proc: Process) -> None:
        """Nothing started yet."""
        self.proc = proc
        self.popen: subprocess.Popen | None = None
        self.state = 'pending'          # pending, running, backoff, done
        self.restarts = 0
        self.restart_at = 0.0
        self.started_at = 0.0
        self.returncode: int | None = None
        self.own_group = True
        self.sent: int | None = None     # the strongest signal sent while stopping
        self.deadline = 0.0
        self.failed = ''                # why this child makes the launcher exit 1
        self.tail: deque[str] = deque(maxlen=TAIL_LINES)
        self.readers: list[threading.Thread] = []
        self.ready = threading.Event()   # its output showed proc.ready_line


class Runner:
    """Starts a plan, watches it, and stops it; :meth:`run` returns the exit code."""

    def __init__(self, plan: Sequence[Process], output: Output, script: Path | None = None,
                 base_env: Mapping[str, str] | None = None) -> None:
        """Prepare one :class:`Child` per process; ``script`` feeds the console node's stdin."""
        self.children = [Child(p) for p in plan]
        self.output = output
        self.script = script
        self.base_env = dict(os.environ if base_env is None else base_env)
        self.prctl = _load_prctl()
        self.stop_signal: int | None = None
        self.from_terminal = False
        self.escalated = False          # a second stop signal: no more grace
        self.started = time.monotonic()

    # -- starting --------------------------------------------------------------------------

    def _env(self, proc: Process) -> dict[str, str]:
        env = dict(self.base_env)
        env.setdefault('PYTHONUNBUFFERED', '1')
        for key, value in proc.env.items():
            if value is None:
                env.pop(key, None)
            else:
                env[key] = value
        return env

    def _start(self, child: Child) -> bool:
        proc = child.proc
        stdin: Any = subprocess.DEVNULL
        stdout: Any = subprocess.PIPE
        script = None
        if proc.console:
            stdout = None
            stdin = None
        # A console node reading the terminal must be in the terminal's foreground
        # process group (the launcher's), or reading would stop it (SIGTTIN).
        child.own_group = not (proc.console and self.script is None and os.isatty(0))
        try:
            if proc.console and self.script is not None:
                script = stdin = open(self.script, 'rb')
            child.popen = subprocess.Popen(
                proc.argv, stdin=stdin, stdout=stdout, stderr=subprocess.PIPE,
                env=self._env(proc), close_fds=True,
                preexec_fn=_child_setup(os.getpid(), child.own_group, self.prctl,
                                        child.proc.nice))
        except (OSError, subprocess.SubprocessError) as error:
            child.state = 'done'
            child.failed = f'could not be started: {error}'
            self.output.launch(f'{proc.name}: cannot start {proc.argv[0]}: {error}')
            return False
        finally:
            if script is not None:
                script.close()
        child.state = 'running'
        child.started_at = time.monotonic()
        child.sent = None
        child.returncode = None
        child.tail = deque(maxlen=TAIL_LINES)
        child.readers = []
        child.ready = threading.Event()
        streams = [(child.popen.stderr, True)]
        if child.popen.stdout is not None:
            streams.insert(0, (child.popen.stdout, False))
        for stream, is_err in streams:
            thread = threading.Thread(target=self._pump, args=(child, stream, is_err),
                                      name=f'launch-{proc.name}', daemon=True)
            thread.start()
            child.readers.append(thread)
        run = f' (restart {child.restarts})' if child.restarts else ''
        self.output.launch(f'{proc.name}: started{run}, pid {child.popen.pid}')
        return True

    def _pump(self, child: Child, stream: IO[bytes], is_err: bool) -> None:
        tail, ready_line = child.tail, child.proc.ready_line
        try:
            for raw in iter(stream.readline, b''):
                text = raw.decode('utf-8', 'replace').rstrip('\r\n')
                tail.append(text)
                self.output.node_line(child.proc.name, text, is_err)
                if ready_line and ready_line in text:
                    child.ready.set()
        except (OSError, ValueError):
            pass
        finally:
            stream.close()

    # -- signals and exits -----------------------------------------------------------------

    def _signal(self, child: Child, sig: int) -> None:
        assert child.popen is not None
        child.sent = sig
        try:
            if child.own_group:
                os.killpg(child.popen.pid, sig)
            else:
                os.kill(child.popen.pid, sig)
        except (ProcessLookupError, PermissionError):
            pass

    def _ended(self, child: Child, returncode: int) -> None:
        """Bookkeeping of a process that exited: sweep its group, drain its output."""
        assert child.popen is not None
        child.returncode = returncode
        child.state = 'done'
        if child.own_group:       # whatever it left behind in its process group
            try:
                os.killpg(child.popen.pid, signal.SIGKILL)
            except (ProcessLookupError, PermissionError):
                pass
        for thread in child.readers:
            thread.join(timeout=2.0)

    def _report(self, child: Child, what: str) -> None:
        assert child.popen is not None
        ran = time.monotonic() - child.started_at
        lines = list(child.tail)
        tail = f'; its last {len(lines)} lines:' if lines else '; it printed nothing'
        self.output.launch(f'{child.proc.name} {what} (pid {child.popen.pid}, after '
                           f'{ran:.1f} s){tail}')
        for line in lines:
            self.output.launch(f'  | {line}')

    def _reap(self) -> str | None:
        """Handle children that exited while the graph runs; return why the graph must stop."""
        reason = None
        for child in self.children:
            if child.state != 'running' or child.popen is None:
                continue
            rc = child.popen.poll()
            if rc is None:
                continue
            self._ended(child, rc)
            name = child.proc.name
            if child.proc.recorder:
                self._report(child, f'(the bag recorder) stopped early: {describe_exit(rc)}')
                child.failed = f'stopped early: {describe_exit(rc)}'
                reason = reason or 'the recorder stopped'
                continue
            policy = child.proc.restart
            if rc != 0:
                self._report(child, f'died: {describe_exit(rc)}')
            if policy.wants_restart(rc, child.restarts):
                delay = policy.delay(child.restarts)
                limit = 'no limit' if policy.max_restarts < 0 else f'of {policy.max_restarts}'
                self.output.launch(f'{name}: restart {child.restarts + 1} ({limit}) in '
                                   f'{delay:.1f} s (restart policy {policy.policy})')
                child.state = 'backoff'
                child.restart_at = time.monotonic() + delay
                continue
            if rc == 0:
                self.output.launch(f'{name} finished: exit code 0; stopping the graph')
                reason = reason or f'{name} finished'
            else:
                used = (f' after {child.restarts} restarts' if child.restarts else '')
                child.failed = f'died: {describe_exit(rc)}{used}'
                self.output.launch(f'{name} is not restarted (restart policy {policy.policy}'
                                   f'{used}); stopping the graph')
                reason = reason or f'{name} died'
        return reason

    def _restart_due(self) -> str | None:
        now = time.monotonic()
        reason = None
        for child in self.children:
            if child.state == 'backoff' and now >= child.restart_at:
                child.restarts += 1
                if not self._start(child):
                    reason = reason or f'{child.proc.name} could not be restarted'
        return reason

    def _await_ready(self, child: Child) -> str | None:
        """Wait until ``child`` printed its ready line; return why the launch must stop."""
        proc = child.proc
        deadline = time.monotonic() + proc.ready_timeout
        while not child.ready.is_set():
            info = self._wait(0.05)
            if info is not None and info.si_signo in _STOP_SIGNALS:
                self.stop_signal = info.si_signo
                self.from_terminal = info.si_code == _SI_KERNEL
                return f'{signal.Signals(info.si_signo).name} received'
            reason = self._reap()
            if reason is not None:
                return reason
            if time.monotonic() >= deadline:
                child.failed = (f'did not print {proc.ready_line!r} within '
                                f'{proc.ready_timeout:g} s')
                self.output.launch(f'{proc.name}: {child.failed}; not starting the rest')
                return f'{proc.name} was not ready'
        self.output.launch(f'{proc.name}: ready after '
                           f'{time.monotonic() - child.started_at:.1f} s')
        return None

    def _wait(self, timeout: float) -> signal.struct_siginfo | None:
        return signal.sigtimedwait(_WAIT_SIGNALS, max(timeout, 0.001))

    # -- stopping --------------------------------------------------------------------------

    def _stop(self, children: list[Child]) -> None:
        """SIGINT ``children`` (their process groups), then SIGTERM, then SIGKILL, until gone."""
        now = time.monotonic()
        for child in children:
            if self.escalated:                   # a second stop signal: no SIGINT grace
                self.output.launch(f'{child.proc.name}: sending SIGTERM at once (escalated)')
                self._signal(child, signal.SIGTERM)
                child.deadline = now + child.proc.kill_timeout
            elif not child.own_group and self.from_terminal and self.stop_signal in (
                    signal.SIGINT, signal.SIGHUP):
                child.sent = self.stop_signal    # the terminal sent it to our group already
                child.deadline = now + child.proc.stop_timeout
            else:
                self._signal(child, signal.SIGINT)
                child.deadline = now + child.proc.stop_timeout
        while True:
            running = [c for c in children if c.state == 'running']
            if not running:
                return
            now = time.monotonic()
            info = self._wait(min(0.5, min(c.deadline for c in running) - now))
            if info is not None and info.si_signo in _STOP_SIGNALS:
                self.output.launch(f'{signal.Signals(info.si_signo).name} again: escalating')
                self.escalated = True
                for child in running:
                    child.deadline = 0.0
            for child in running:
                assert child.popen is not None
                rc = child.popen.poll()
                if rc is not None:
                    self._ended(child, rc)
                    self._judge_stop(child, rc)
                    continue
                if time.monotonic() < child.deadline:
                    continue
                name, waited = child.proc.name, child.proc.stop_timeout
                if child.sent in (signal.SIGINT, signal.SIGHUP):
                    sent = signal.Signals(child.sent).name
                    self.output.launch(f'{name} did not stop within {waited:g} s of {sent}: '
                                       f'sending SIGTERM')
                    self._signal(child, signal.SIGTERM)
                    child.deadline = time.monotonic() + child.proc.kill_timeout
                elif child.sent == signal.SIGTERM:
                    self.output.launch(f'{name} did not stop within {child.proc.kill_timeout:g}'
                                       f' s of SIGTERM: sending SIGKILL')
                    self._signal(child, signal.SIGKILL)
                    child.deadline = time.monotonic() + 5.0
                else:
                    self.output.launch(f'{name} (pid {child.popen.pid}) survives SIGKILL '
                                       f'(uninterruptible?); giving up on it')
                    child.state = 'done'
                    child.failed = 'survived SIGKILL'

    def _judge_stop(self, child: Child, rc: int) -> None:
        name = child.proc.name
        if child.sent in (signal.SIGINT, signal.SIGHUP) and rc in (0, -child.sent,
                                                                   128 + child.sent):
            return
        if child.sent in (signal.SIGTERM, signal.SIGKILL):
            child.failed = f'needed {signal.Signals(child.sent).name} to stop'
            self.output.launch(f'{name} stopped only after {signal.Signals(child.sent).name} '
                               f'({describe_exit(rc)})')
        else:
            child.failed = f'stopped with {describe_exit(rc)}'
            self._report(child, f'stopped with {describe_exit(rc)}')

    def _shutdown(self) -> None:
        """Stop the console node first, then the other nodes, the recorder last.

        The nodes are stopped one at a time, the last started first, each
        after the previous one has exited. Stopped together they tear their
        DDS participants down at the same moment, and Fast DDS 2.14 (the
        Jazzy wheels' RMW) can deadlock in ``DomainParticipant::set_listener``
        while destroying a participant that is processing another one's
        departure: the process then ignores SIGINT and SIGTERM and needs
        SIGKILL. That happened to 5 of 378 stops of the ground-station graph
        (docs/LAUNCH.md has the measurement).
        """
        for child in self.children:
            if child.state == 'backoff':
                child.state = 'done'
                if child.returncode:
                    child.failed = f'died: {describe_exit(child.returncode)}'
        console = [c for c in self.children if c.proc.console and c.state == 'running']
        nodes = [c for c in self.children if not c.proc.console and not c.proc.recorder
                 and c.state == 'running']
        recorder = [c for c in self.children if c.proc.recorder and c.state == 'running']
        if console:
            self._stop(console)
        waiting = list(reversed(nodes))
        while waiting:
            if self.escalated:                  # in a hurry: the rest together
                self._stop(waiting)
                break
            self._stop([waiting.pop(0)])
        if recorder:
            self._stop(recorder)

    # -- the whole run ---------------------------------------------------------------------

    def run(self, duration: float | None = None) -> int:
        """Start everything, wait for the end (``duration`` s, a signal or a death), stop all.

        Returns:
            0 when every process ended cleanly, 1 when one failed, 128 + N
            after signal N (SIGINT: 130) with every process ending cleanly.
        """
        old_mask = signal.pthread_sigmask(signal.SIG_BLOCK, _WAIT_SIGNALS)
        try:
            return self._run(duration)
        finally:
            signal.pthread_sigmask(signal.SIG_SETMASK, old_mask)

    def _run(self, duration: float | None) -> int:
        self.started = time.monotonic()
        reason = None
        for child in self.children:
            if not self._start(child):
                reason = f'{child.proc.name} could not be started'
                break
            if child.proc.ready_line:
                reason = self._await_ready(child)
                if reason is not None:
                    break
        end_at = time.monotonic() + duration if duration and reason is None else None
        while reason is None:
            now = time.monotonic()
            wake = [c.restart_at for c in self.children if c.state == 'backoff']
            if end_at is not None:
                wake.append(end_at)
            info = self._wait(min([0.5, *(w - now for w in wake)]))
            if info is not None and info.si_signo in _STOP_SIGNALS:
                self.stop_signal = info.si_signo
                self.from_terminal = info.si_code == _SI_KERNEL
                reason = f'{signal.Signals(info.si_signo).name} received'
                break
            reason = self._reap()
            if reason is None:
                reason = self._restart_due()
            if reason is None and end_at is not None and time.monotonic() >= end_at:
                reason = f'--duration {duration:g} s elapsed'
        self.output.launch(f'stopping the graph: {reason}')
        self._shutdown()
        failed = [c for c in self.children if c.failed]
        elapsed = time.monotonic() - self.started
        if failed:
            what = '; '.join(f'{c.proc.name} {c.failed}' for c in failed)
            self.output.launch(f'stopped after {elapsed:.1f} s, exit code 1: {what}')
            return EXIT_FAILURE
        code = 128 + self.stop_signal if self.stop_signal else EXIT_OK
        count = len(self.children)
        self.output.launch(f'stopped after {elapsed:.1f} s: all {count} '
                           f'process{"es" if count != 1 else ""} ended cleanly (exit code {code})')
        return code


# --------------------------------------------------------------------------------------------
# The command line


EPILOG = """\
exit codes:
  0        every process ended cleanly (--duration elapsed, or a node finished with 0)
  1        a node died and was not restarted, could not be started, or had to be
           stopped with SIGTERM/SIGKILL; the recorder stopped early
  2        bad usage, graph file or parameter file (nothing was started)
  128+N    stopped by signal N (SIGINT 130, SIGTERM 143, SIGHUP 129), all ended cleanly

The graph file format, the stop sequence and examples: docs/LAUNCH.md.
"""


def build_parser() -> argparse.ArgumentParser:
    """The argument parser of ``scripts/launch.py``."""
    parser = argparse.ArgumentParser(
        prog='launch.py', epilog=EPILOG, formatter_class=argparse.RawDescriptionHelpFormatter,
        description='Start a node graph (a YAML file, e.g. graphs/sim.yaml): every node its own '
                    'process with --ros-args (or the nodes of one process: group together in '
                    'one), output prefixed per process; Ctrl-C stops it all.')
    parser.add_argument('graph', help='the graph file')
    parser.add_argument('--only', choices=GROUPS,
                        help='start only the ground station (gs) or the vehicle (uav) nodes')
    parser.add_argument('--namespace', metavar='NS',
                        help='a second, separate graph: prefix every node namespace and '
                             'every topic of the graph\'s topics: list with NS (uav2: '
                             '/uav -> /uav2/uav, /uav/imu -> /uav2/uav/imu)')
    parser.add_argument('--params', metavar='FILE',
                        help='parameter overrides (node_name: {ros__parameters: ...}, /** for '
                             "all) applied after the nodes' own files and parameters")
    parser.add_argument('--record', metavar='DIR',
                        help='record every topic into the bag DIR (must not exist): the '
                             'recorder starts first and stops last')
    parser.add_argument('--duration', metavar='S', type=float,
                        help='stop the graph after S seconds (exit 0 if everything ended '
                             'cleanly)')
    parser.add_argument('--script', metavar='FILE',
                        help="feed the console node's stdin from FILE instead of the terminal")
    parser.add_argument('--skip', metavar='NODE', action='append', default=[],
                        help='do not start this node (repeatable)')
    parser.add_argument('--with', dest='include', metavar='NODE', action='append', default=[],
                        help='also start this optional node (optional: true in the graph; '
                             'repeatable)')
    parser.add_argument('--own-process', metavar='NODE', action='append', default=[],
                        help='run this node in a process of its own even if the graph puts it '
                             'in a process group (repeatable)')
    parser.add_argument('--no-process-groups', action='store_true',
                        help='ignore the process: keys: every node in its own process')
    parser.add_argument('--dry-run', action='store_true',
                        help='print the command lines and exit (parameter files are written '
                             'to a temporary folder, kept)')
    parser.add_argument('--list', action='store_true', help='list the nodes and exit')
    parser.add_argument('--color', choices=('auto', 'always', 'never'), default='auto',
                        help='colour the prefixes (auto: when stdout is a terminal)')
    return parser


def _list_lines(graph: Graph, nodes: Sequence[NodeSpec],
                processes: Mapping[str, str | None] | None = None) -> list[str]:
    rows = [('NAME', 'GROUP', 'PROCESS', 'NAMESPACE', 'RUNS', 'RESTART', '')]
    processes = processes or {}
    for n in nodes:
        runs = f'{n.package}/{n.executable}' if n.package else shlex.join(n.command)
        restart = n.restart.policy if n.restart.policy == 'never' else (
            f'{n.restart.policy} (max {n.restart.max_restarts})')
        rows.append((n.name, n.group, processes.get(n.name) or '-', n.namespace, runs, restart,
                     'console' if n.console else ''))
    widths = [max(len(r[i]) for r in rows) for i in range(len(rows[0]))]
    lines = [f'{graph.path}: {graph.description}'.rstrip(': ')] if graph.description else []
    lines += ['  '.join(c.ljust(w) for c, w in zip(r, widths, strict=True)).rstrip()
              for r in rows]
    return lines


def _check_options(args: argparse.Namespace, nodes: Sequence[NodeSpec]) -> None:
    if args.duration is not None and not args.duration > 0:
        raise GraphError(f'--duration: must be > 0 s, not {args.duration:g}')
    if args.script is not None:
        if not any(n.console for n in nodes):
            raise GraphError('--script: no node of the selection has console: true')
        if not Path(args.script).is_file():
            raise GraphError(f'--script: {args.script}: no such file')
    if args.record is not None and Path(args.record).exists():
        raise GraphError(f'--record: {args.record} already exists (a bag is written into a new '
                         f'directory)')
    if args.params is not None and not Path(args.params).is_file():
        raise GraphError(f'--params: {args.params}: no such file')


def main(argv: Sequence[str] | None = None) -> int:
    """Run ``scripts/launch.py``; returns the exit code (see ``--help``)."""
    args = build_parser().parse_args(argv)
    params_dir: Path | None = None
    try:
        graph = load_graph(args.graph)
        nodes = select_nodes(graph, args.only, args.namespace, args.include)
        unknown = sorted(set(args.skip) - {n.name for n in graph.nodes})
        if unknown:
            raise GraphError(f"--skip: no node named {', '.join(unknown)} in {graph.path}")
        nodes = [n for n in nodes if n.name not in args.skip]
        if not nodes:
            raise GraphError('--skip: nothing left to start')
        unknown = sorted(set(args.own_process) - {n.name for n in graph.nodes})
        if unknown:
            raise GraphError(f"--own-process: no node named {', '.join(unknown)} in "
                             f'{graph.path}')
        _check_options(args, nodes)
        if args.list:
            print('\n'.join(_list_lines(graph, nodes, process_names(
                nodes, args.own_process, not args.no_process_groups))))
            return EXIT_OK
        params_dir = Path(tempfile.mkdtemp(prefix='vaa-launch-'))
        plan = build_plan(graph, os.environ, params_dir, only=args.only,
                          namespace=args.namespace, params=args.params, record=args.record,
                          skip=args.skip, own_process=args.own_process,
                          process_groups=not args.no_process_groups, include=args.include)
    except GraphError as error:
        if params_dir is not None:
            shutil.rmtree(params_dir, ignore_errors=True)
        print(f'launch.py: error: {error}', file=sys.stderr)
        return EXIT_USAGE
    if args.dry_run:
        for proc in plan:
            what = 'bag recorder' if proc.recorder else (
                f'group {proc.group}, namespace {proc.namespace}'
                + (', console' if proc.console else '')
                + (f", process of {len(proc.nodes)} node{'s' if len(proc.nodes) != 1 else ''}: "
                   f"{', '.join(proc.nodes)}" if proc.nodes else ''))
            print(f'# {proc.name} ({what})')
            print(proc.shell_line())
        print(f'# parameter files written to {params_dir} (kept)')
        return EXIT_OK
    colour = args.color == 'always' or (args.color == 'auto' and sys.stdout.isatty()
                                        and not os.environ.get('NO_COLOR'))
    env = dict(os.environ)
    if colour:
        env.setdefault('RCUTILS_COLORIZED_OUTPUT', '1')
    output = Output([p.name for p in plan], colour)
    try:
        return Runner(plan, output, Path(args.script) if args.script else None, env).run(
            args.duration)
    finally:
        shutil.rmtree(params_dir, ignore_errors=True)
