"""The command line of ``scripts/launch.py``: options, ``--list``, ``--dry-run``, exit codes."""

from __future__ import annotations

import argparse
import os
import shlex
import shutil
import sys
import tempfile
from collections.abc import Mapping, Sequence
from pathlib import Path

from vaa_launch.errors import EXIT_OK, EXIT_USAGE, GraphError
from vaa_launch.plan import build_plan, process_names
from vaa_launch.schema import GROUPS, Graph, NodeSpec, load_graph, select_nodes
from vaa_launch.supervise import Output, Runner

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
