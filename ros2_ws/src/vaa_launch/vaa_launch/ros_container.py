"""Several nodes in one process: one rclpy context, one executor (a process group of the launcher).

Like a ROS 2 component container, for this project's Python nodes: each node
is still its own rclpy node with its own name, namespace, parameters and
remaps (its own ``--ros-args``, applied with ``use_global_arguments=False``),
but all of them share one DDS participant and one executor, so a message
between two of them does not cross a process boundary. ``scripts/launch.py``
runs it for the nodes of a graph that share a ``process:`` name
(docs/LAUNCH.md, "Process groups")::

    python -m vaa_launch.ros_container [--process NAME] [--log-level LEVEL]
        --node NODE PACKAGE EXECUTABLE [--ros-args ARG...]
        [--node NODE PACKAGE EXECUTABLE [--ros-args ARG...]]...

Each ``--node`` starts one node: NODE is its name in the graph (used in
reports), PACKAGE and EXECUTABLE name its console script (``vaa_sim sim``),
and everything after ``--ros-args`` up to the next ``--node`` is that node's
own ROS arguments. The node class is the ``NODE_CLASS`` attribute of the
module of the console script's entry point (``sim = vaa_sim.sim_node:main``
-> ``vaa_sim.sim_node.NODE_CLASS``); its parameter errors are the
``config_errors=`` that the module's ``main`` passes to
``vaa_common.ros_node.run_node`` (read from the source, not run).

Nodes on ``use_sim_time`` share one ``/clock`` subscription: rclpy gives
every node its own, so a group of three would run three Python callbacks per
``/clock`` message where one does (:func:`share_sim_clock`).

Exit codes follow ``run_node``: 0 after SIGINT or an external shutdown (or
the largest integer ``exit_code`` attribute of the nodes, if one is set);
2 for a parameter error while a node is built (logged as fatal by that
node's name); 1 when a node cannot be built or one of its callbacks raises,
reported as ``container NAME: node NODE failed: ...`` after the traceback;
2 for bad usage.
"""

from __future__ import annotations

import ast
import importlib
import importlib.metadata
import inspect
import sys
import traceback
from collections.abc import Sequence
from dataclasses import dataclass, field
from types import ModuleType, TracebackType
from typing import Any

USAGE = """\
usage: python -m vaa_launch.ros_container [--process NAME] [--log-level LEVEL]
           --node NODE PACKAGE EXECUTABLE [--ros-args ARG...]
           [--node NODE PACKAGE EXECUTABLE [--ros-args ARG...]]...

Run several nodes in one process with one rclpy context and one executor.

  --process NAME     the process's name in reports (default: container)
  --log-level LEVEL  rcl's global --log-level for every node of the process
  --node NODE PACKAGE EXECUTABLE
                     one node: NODE names it in reports, PACKAGE EXECUTABLE is
                     its console script (as for ros2 run); the class is the
                     NODE_CLASS of the entry point's module
  --ros-args ARG...  that node's own ROS arguments, up to the next --node
                     (-r __node:=N -r __ns:=NS --params-file F -p k:=v -r a:=b)

exit codes: 0 clean stop (or the largest exit_code attribute of a node),
1 a node failed (built or in a callback; named on stderr), 2 bad usage or a
parameter error while building a node.
"""


class UsageError(Exception):
    """The command line is wrong."""


@dataclass
class NodeEntry:
    """One ``--node`` of the command line."""

    name: str
    package: str
    executable: str
    ros_args: list[str] = field(default_factory=list)

    @property
    def cli_args(self) -> list[str]:
        """The node's own arguments for ``Node(cli_args=...)``."""
        return ['--ros-args', *self.ros_args] if self.ros_args else []


@dataclass
class Options:
    """The parsed command line."""

    process: str = 'container'
    log_level: str | None = None
    nodes: list[NodeEntry] = field(default_factory=list)
    help: bool = False


def parse_args(argv: Sequence[str]) -> Options:
    """Parse the grammar of the module docstring.

    Raises:
        UsageError: naming what is wrong.
    """
    opts = Options()
    i = 0
    argv = list(argv)
    while i < len(argv):
        arg = argv[i]
        if arg in ('-h', '--help'):
            opts.help = True
            return opts
        if arg in ('--process', '--log-level'):
            if i + 1 >= len(argv):
                raise UsageError(f'{arg} needs a value')
            if arg == '--process':
                opts.process = argv[i + 1]
            else:
                opts.log_level = argv[i + 1]
            i += 2
            continue
        if arg == '--node':
            words = argv[i + 1:i + 4]
            if len(words) < 3 or any(w.startswith('-') for w in words):
                raise UsageError('--node needs NODE PACKAGE EXECUTABLE')
            entry = NodeEntry(*words)
            i += 4
            if i < len(argv) and argv[i] == '--ros-args':
                i += 1
                while i < len(argv) and argv[i] != '--node':
                    entry.ros_args.append(argv[i])
                    i += 1
            if any(n.name == entry.name for n in opts.nodes):
                raise UsageError(f'two --node entries are named {entry.name}')
            opts.nodes.append(entry)
            continue
        raise UsageError(f'unexpected argument {arg!r} (ROS arguments go after a --node '
                         f'entry, behind --ros-args)')
    if not opts.nodes:
        raise UsageError('no --node given')
    return opts


def _normal(name: str) -> str:
    return name.replace('-', '_').lower()


def find_entry_point(package: str, executable: str) -> importlib.metadata.EntryPoint:
    """The console-script entry point ``executable`` of the distribution ``package``.

    Raises:
        UsageError: there is none; names the package's console scripts.
    """
    eps = importlib.metadata.entry_points(group='console_scripts')
    mine = [ep for ep in eps if ep.dist is not None and _normal(ep.dist.name) == _normal(package)]
    for ep in mine:
        if ep.name == executable:
            return ep
    have = ', '.join(sorted(ep.name for ep in mine)) or 'none'
    raise UsageError(f"package '{package}' has no console script '{executable}' "
                     f'(it has: {have})')


def config_errors_of(module: ModuleType) -> tuple[type[BaseException], ...]:
    """The ``config_errors=`` that the module's ``main`` passes to ``run_node``, or ()."""
    try:
        tree = ast.parse(inspect.getsource(module))
    except (OSError, TypeError, SyntaxError):
        return ()
    for fn in tree.body:
        if not (isinstance(fn, ast.FunctionDef) and fn.name == 'main'):
            continue
        for call in ast.walk(fn):
            if not (isinstance(call, ast.Call) and getattr(call.func, 'id', getattr(
                    call.func, 'attr', None)) == 'run_node'):
                continue
            for kw in call.keywords:
                if kw.arg == 'config_errors':
                    try:
                        value = eval(compile(ast.Expression(kw.value), module.__name__, 'eval'),
                                     vars(module))
                    except Exception:       # noqa: BLE001 - a name we cannot evaluate
                        return ()
                    value = value if isinstance(value, tuple) else (value,)
                    return tuple(v for v in value
                                 if isinstance(v, type) and issubclass(v, BaseException))
    return ()


def node_class_of(entry: NodeEntry) -> tuple[type, tuple[type[BaseException], ...]]:
    """The ``NODE_CLASS`` of the entry's module and that module's parameter errors.

    Raises:
        UsageError: no such console script, or its module has no ``NODE_CLASS``.
    """
    ep = find_entry_point(entry.package, entry.executable)
    module_name = ep.value.split(':', 1)[0].strip()
    module = importlib.import_module(module_name)
    cls = getattr(module, 'NODE_CLASS', None)
    if not isinstance(cls, type):
        raise UsageError(f'{module_name} (console script {entry.package} {entry.executable}) '
                         f'has no NODE_CLASS: it cannot run in a process group')
    return cls, config_errors_of(module)


def failing_node(tb: TracebackType | None, nodes: Sequence[tuple[NodeEntry, Any]]
                 ) -> NodeEntry | None:
    """The node whose method raised: the innermost traceback frame whose ``self`` is one."""
    by_id = {id(node): entry for entry, node in nodes}
    found = None
    while tb is not None:
        owner = tb.tb_frame.f_locals.get('self')
        if owner is not None and id(owner) in by_id:
            found = by_id[id(owner)]
        tb = tb.tb_next
    return found


def share_sim_clock(nodes: Sequence[Any]) -> int:
    """Drive the clocks of the group's sim-time nodes from one ``/clock`` subscription.

    The first node with ``use_sim_time`` keeps its time source (and its
    subscription); every other one drops its subscription and has its clock
    attached to that time source, so each ``/clock`` message sets all their
    clocks (and fires their timers) in one callback. Uses rclpy's
    ``Node._time_source`` (rclpy 7.1: ``TimeSource.detach_node`` and
    ``attach_clock``). A later change of ``use_sim_time`` on a node other than
    the first no longer reaches its clock. Returns how many subscriptions went.
    """
    on_sim_time = [n for n in nodes if n.get_parameter('use_sim_time').value]
    if len(on_sim_time) < 2:
        return 0
    shared = on_sim_time[0]._time_source
    for node in on_sim_time[1:]:
        node._time_source.detach_node()
        shared.attach_clock(node.get_clock())
    return len(on_sim_time) - 1


def _report(process: str, node: str | None, error: BaseException) -> None:
    traceback.print_exception(error, file=sys.stderr)
    line = traceback.format_exception_only(error)[-1].strip()
    who = f'node {node}' if node else 'a node (which one is not known)'
    print(f'container {process}: {who} failed: {line}', file=sys.stderr, flush=True)


def run(opts: Options) -> int:
    """Build every node, spin them with one executor, tear down; return the exit code."""
    import rclpy
    from rclpy.exceptions import ParameterException
    from rclpy.executors import ExternalShutdownException

    from vaa_common import ros_local, ros_node

    still_running = ros_node._still_running
    classes = []
    for entry in opts.nodes:
        try:
            classes.append(node_class_of(entry))
        except (UsageError, ImportError) as error:
            print(f'container {opts.process}: node {entry.name}: {error}', file=sys.stderr)
            return 2
    # Not sys.argv (rclpy's default): the per-node arguments are no global ones.
    rclpy.init(args=['vaa_launch.ros_container', *(['--ros-args', '--log-level', opts.log_level]
                                              if opts.log_level else [])])
    built: list[tuple[NodeEntry, Any]] = []
    code = 0
    executor = None
    ros_local.begin_group()
    try:
        for entry, (cls, config_errors) in zip(opts.nodes, classes, strict=True):
            try:
                node = cls(cli_args=entry.cli_args, use_global_arguments=False)
            except (ParameterException, *config_errors) as error:
                rclpy.logging.get_logger(entry.name).fatal(f'bad parameter: {error}')
                return 2
            except KeyboardInterrupt:
                return 0
            except Exception as error:      # noqa: BLE001 - reported by name
                if not still_running():
                    return 0
                _report(opts.process, entry.name, error)
                return 1
            built.append((entry, node))
        for subscriber, topic in ros_local.end_group():
            rclpy.logging.get_logger(opts.process).info(
                f'{topic} reaches {subscriber} by a direct call (in-process)')
        share_sim_clock([node for _, node in built])
        try:
            executor = ros_node.make_executor()
        except ValueError as error:         # VAA_EXECUTOR=typo
            print(f'container {opts.process}: {error}', file=sys.stderr)
            return 2
        except KeyboardInterrupt:
            return 0
        try:
            for _, node in built:
                executor.add_node(node)
            ros_node.spin(executor)
        except (KeyboardInterrupt, ExternalShutdownException):
            pass
        except SystemExit as done:
            code = done.code if isinstance(done.code, int) else (0 if done.code is None else 1)
        except Exception as error:          # noqa: BLE001 - reported by name
            if still_running():
                entry = failing_node(error.__traceback__, built)
                _report(opts.process, entry.name if entry else None, error)
                return 1
    finally:
        ros_local.end_group()        # (a no-op unless a node failed while being built)
        with ros_node.teardown_watchdog():
            try:
                if executor is not None:
                    try:
                        executor.shutdown(timeout_sec=1.0)
                    except Exception:       # noqa: BLE001
                        if rclpy.ok():
                            raise
                for entry, node in reversed(built):
                    try:
                        node.destroy_node()
                    except Exception as error:   # noqa: BLE001
                        if rclpy.ok():
                            _report(opts.process, entry.name, error)
            finally:
                rclpy.try_shutdown()
    # After the teardown: a node may set its exit code while it is destroyed (the
    # simulator's referee judges the flight then).
    codes = [getattr(node, 'exit_code', None) for _, node in built]
    codes = [c for c in codes if isinstance(c, int) and not isinstance(c, bool)]
    return max([code, *codes])


def main(argv: Sequence[str] | None = None) -> int:
    """``python -m vaa_launch.ros_container``; returns the exit code."""
    try:
        opts = parse_args(sys.argv[1:] if argv is None else argv)
    except UsageError as error:
        print(f'container: error: {error} (see --help)', file=sys.stderr)
        return 2
    if opts.help:
        print(USAGE, end='')
        return 0
    return run(opts)


if __name__ == '__main__':
    sys.exit(main())
