"""The plan of a launch: the processes to start and their command lines (pure).

:func:`build_plan` turns a validated :class:`~vaa_launch.schema.Graph` into one
:class:`Process` per node, or per process group (the nodes sharing a ``process:``
name run in one ``python -m vaa_launch.ros_container``), plus the bag recorder when
asked; ``launch.py --dry-run`` prints it. Nothing here starts a process.
"""

from __future__ import annotations

import shlex
import sys
from collections.abc import Callable, Collection, Iterable, Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path

from vaa_launch.ament import find_executable, substitute
from vaa_launch.errors import GraphError, Where
from vaa_launch.params import ParamSection, parameter_value, read_param_sections, section_applies
from vaa_launch.schema import (
    Graph,
    NodeSpec,
    RestartPolicy,
    join_name,
    normalize_namespace,
    prefix_namespace,
    select_nodes,
)

#: The program that runs a process group (docs/LAUNCH.md, "Process groups").
CONTAINER_MODULE = 'vaa_launch.ros_container'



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
        nodes: the nodes of a process group (``vaa_launch.ros_container``); () for a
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
    where = Where(str(graph.path), spec.name)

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
                   topic_prefix: str | None, where: Where, sub: Callable[[str, str], str],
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
    """One process group: ``python -m vaa_launch.ros_container`` with every member's arguments.

    Command line: ``PYTHON -m vaa_launch.ros_container --process NAME [--log-level L]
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
        where = Where(str(graph.path), spec.name)

        def sub(text: str, fld: str, where: Where = where) -> str:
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
    lead_where = Where(str(graph.path), lead.name)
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
        sys.executable, '-m', 'vaa_ros2cli.bag', 'record', '-a', '-o']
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


