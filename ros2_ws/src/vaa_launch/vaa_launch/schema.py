"""The graph file of the launcher: its YAML schema, validated into :class:`Graph` (pure).

A graph (docs/LAUNCH.md has the format) lists nodes, each with a package and an
executable (started like ``ros2 run`` with ``--ros-args``) or a plain command, a
group (``gs`` or ``uav``), a namespace, parameters, remaps, a restart policy and
optionally a process group (``process: NAME``). :func:`load_graph` reads a file and
raises :class:`GraphError` naming the node and the field of anything wrong; nothing
is started from a graph that does not validate. Stdlib and PyYAML only.
"""

from __future__ import annotations

import re
from collections.abc import Collection, Mapping, Sequence
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import Any

import yaml

from vaa_launch.errors import GraphError, Loader, Where, yaml_error
from vaa_launch.params import parameter_value

#: Groups of nodes: the ground station and the vehicle (``--only``).
GROUPS = ('gs', 'uav')
#: Restart policies of a node.
RESTART_POLICIES = ('never', 'on-failure', 'always')
#: Log levels accepted by ``--ros-args --log-level``.
LOG_LEVELS = ('debug', 'info', 'warn', 'error', 'fatal')
#: Names that the launcher uses for its own output prefixes.
RESERVED_NAMES = ('launch', 'recorder')

NODE_KEYS = ('name', 'package', 'executable', 'command', 'args', 'namespace', 'group',
             'param_files', 'parameters', 'remap', 'env', 'restart', 'console', 'ros_args',
             'log_level', 'stop_timeout', 'kill_timeout', 'process', 'nice', 'optional')
ROS_ARGS_KEYS = ('namespace', 'param_files', 'parameters', 'remap', 'log_level')
DEFAULTABLE_KEYS = tuple(k for k in NODE_KEYS
                         if k not in ('name', 'console', 'process', 'optional'))
#: Keys that every node of one process group must give the same value (the process has one).
PROCESS_SHARED_KEYS = ('env', 'restart', 'log_level')
GRAPH_KEYS = ('description', 'defaults', 'nodes', 'recorder', 'topics')
RESTART_KEYS = ('policy', 'max_restarts', 'backoff', 'backoff_max')
RECORDER_KEYS = ('command', 'stop_timeout', 'kill_timeout', 'ready_line', 'ready_timeout',
                 'nice')
#: niceness a graph may give a process (``nice`` key): 0 (normal) .. 19 (lowest priority)
NICE_RANGE = (0, 19)

_NAME = re.compile(r'[A-Za-z_][A-Za-z0-9_]*')
_TOPIC = re.compile(r'(/[A-Za-z_][A-Za-z0-9_]*)+')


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
            project's ``python -m vaa_ros2cli.bag record -a -o``.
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


def _check_keys(data: Mapping, known: Sequence[str], where: Where, prefix: str = '') -> None:
    import difflib
    for key in data:
        if key not in known:
            close = difflib.get_close_matches(str(key), known, n=1)
            hint = f"; did you mean '{close[0]}'?" if close else f" (known: {', '.join(known)})"
            raise where.error(f'{prefix}{key}', f'unknown field{hint}')


def _string(value: Any, where: Where, fld: str) -> str:
    if not isinstance(value, str) or not value:
        raise where.error(fld, f'must be a non-empty string, not {value!r}')
    return value


def _strings(value: Any, where: Where, fld: str) -> tuple[str, ...]:
    if not isinstance(value, list):
        raise where.error(fld, f'must be a list of strings, not {value!r}')
    out = []
    for i, item in enumerate(value):
        if isinstance(item, bool) or not isinstance(item, str | int | float):
            raise where.error(f'{fld}[{i}]', f'must be a string, not {item!r}')
        out.append(str(item))
    return tuple(out)


def _bool(value: Any, where: Where, fld: str) -> bool:
    if not isinstance(value, bool):
        raise where.error(fld, f'must be true or false, not {value!r}')
    return value


def _seconds(value: Any, where: Where, fld: str, minimum: float = 0.0) -> float:
    if isinstance(value, bool) or not isinstance(value, int | float) or not value >= minimum \
            or value == float('inf'):
        raise where.error(fld, f'must be a number of seconds >= {minimum:g}, not {value!r}')
    return float(value)


def _nice(value: Any, where: Where, fld: str) -> int:
    low, high = NICE_RANGE
    if isinstance(value, bool) or not isinstance(value, int) or not low <= value <= high:
        raise where.error(fld, f'must be an integer niceness {low}..{high}, not {value!r}')
    return value


def _mapping(value: Any, where: Where, fld: str) -> dict:
    if not isinstance(value, dict):
        raise where.error(fld, f'must be a mapping, not {value!r}')
    return value


def normalize_namespace(namespace: str, where: Where | None = None, fld: str = 'namespace'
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


def _flatten(params: Mapping, where: Where, fld: str, prefix: str = '') -> dict[str, Any]:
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


def _restart(value: Any, where: Where) -> RestartPolicy:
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


def parse_node(data: Any, defaults: Mapping, where: Where, index: int) -> NodeSpec:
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
    where = Where(where.source, name)
    _check_keys(data, NODE_KEYS, where)
    if name in RESERVED_NAMES:
        raise where.error('name', f"'{name}' is reserved for the launcher's own output")
    merged = {**defaults, **data}
    kwargs = _program(merged, where)
    kwargs.update(_ros_keys(merged, where))
    kwargs.update(_process_keys(merged, where))
    if data.get('process') is not None:
        kwargs['process'] = _process_group(data['process'], 'package' in kwargs, kwargs, where)
    if not kwargs.get('ros_args', True):
        # A plain command takes no --ros-args: refuse what would need them; defaults of
        # those keys do not apply to it.
        for key in ROS_ARGS_KEYS:
            if key in data:
                raise where.error(key, 'needs --ros-args, but ros_args is false')
            kwargs.pop(key, None)
    return NodeSpec(name=name, **kwargs)


def _program(merged: Mapping, where: Where) -> dict[str, Any]:
    """What to run: ``package`` + ``executable`` (like ``ros2 run``) or a ``command``; its args."""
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
    if 'args' in merged:
        kwargs['args'] = _strings(merged['args'], where, 'args')
    return kwargs


def _ros_keys(merged: Mapping, where: Where) -> dict[str, Any]:
    """What goes into ``--ros-args``: group, namespace, parameters, remaps, log level."""
    if 'group' not in merged:
        raise where.error('group', f"missing: one of {', '.join(GROUPS)}")
    if merged['group'] not in GROUPS:
        raise where.error('group', f"{merged['group']!r} is not one of {', '.join(GROUPS)}")
    kwargs: dict[str, Any] = {'group': merged['group']}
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
    if merged.get('log_level') is not None:
        if merged['log_level'] not in LOG_LEVELS:
            raise where.error('log_level', f"{merged['log_level']!r} is not one of "
                                           f"{', '.join(LOG_LEVELS)}")
        kwargs['log_level'] = merged['log_level']
    return kwargs


def _process_keys(merged: Mapping, where: Where) -> dict[str, Any]:
    """How the process runs: environment, restart, flags, stop timeouts, niceness."""
    kwargs: dict[str, Any] = {}
    if 'env' in merged:
        kwargs['env'] = _environment(merged['env'], where)
    if 'restart' in merged:
        kwargs['restart'] = _restart(merged['restart'], where)
    for key in ('console', 'ros_args', 'optional'):
        if key in merged:
            kwargs[key] = _bool(merged[key], where, key)
    for key in ('stop_timeout', 'kill_timeout'):
        if key in merged:
            kwargs[key] = _seconds(merged[key], where, key, minimum=0.1)
    if 'nice' in merged:
        kwargs['nice'] = _nice(merged['nice'], where, 'nice')
    return kwargs


def _environment(value: Any, where: Where) -> dict[str, str | None]:
    """The ``env`` mapping: variable name -> string, or None to unset it."""
    env: dict[str, str | None] = {}
    for key, item in _mapping(value, where, 'env').items():
        if not isinstance(key, str) or not re.fullmatch(r'[A-Za-z_][A-Za-z0-9_]*', key):
            raise where.error('env', f'{key!r} is not a valid environment variable name')
        if isinstance(item, bool) or not (item is None or isinstance(item, str | int | float)):
            raise where.error(f'env.{key}', f'must be a string (or null: unset), not {item!r}')
        env[key] = None if item is None else str(item)
    return env


def _process_group(process: Any, has_package: bool, kwargs: Mapping, where: Where) -> str:
    """The ``process`` key: a valid name, and a node that a process group can build."""
    if not isinstance(process, str) or not _NAME.fullmatch(process):
        raise where.error('process', f'{process!r} is not a valid process name (letters, '
                                     f'digits and _, not starting with a digit)')
    if process in RESERVED_NAMES:
        raise where.error('process', f"'{process}' is reserved for the launcher's own output")
    if not has_package:
        raise where.error('process', 'only a package + executable node can run in a '
                                     'process group, not a command')
    if not kwargs.get('ros_args', True):
        raise where.error('process', 'a node with ros_args: false cannot run in a process '
                                     'group')
    if kwargs.get('args'):
        raise where.error('process', 'a node with args cannot run in a process group (the '
                                     'group builds the node class; args reach only main)')
    return process


def parse_graph(data: Any, path: Path) -> Graph:
    """Validate the content of a graph file (already loaded from YAML).

    Raises:
        GraphError: the first problem found, naming the node and field.
    """
    source = str(path)
    top = Where(source)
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
            raise Where(source, node.name).error('name', 'two nodes have this name')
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
        where = Where(source, node.name)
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
        data = yaml.load(text, Loader=Loader)
    except yaml.YAMLError as error:
        raise yaml_error(str(path), error) from None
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


