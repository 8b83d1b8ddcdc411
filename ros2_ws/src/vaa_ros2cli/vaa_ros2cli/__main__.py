"""``python -m vaa_ros2cli``: the dispatcher of the ``ros2`` subset.

Parses ``ros2 <command> <verb> ...`` with :mod:`vaa_ros2cli.parsers` and imports
the module that runs the verb only then (``ros2 --help`` loads no ROS library).
``ros2 bag ...`` hands everything after ``bag`` to ``vaa_ros2cli.bag.main(argv)``.
Exit codes: 0 success, 1 a failure (one line on stderr), 2 a usage error, 130 Ctrl-C.
"""

from __future__ import annotations

import importlib
import os
import sys
from collections.abc import Sequence

from vaa_ros2cli.common import CliError
from vaa_ros2cli.parsers import build_parser

BAG_MODULE = 'vaa_ros2cli.bag'


def _command_index(argv: list[str]) -> int | None:
    """Index of the command word (the first argument that is not a global option)."""
    for index, arg in enumerate(argv):
        if arg == '--use-python-default-buffering':
            continue
        return None if arg.startswith('-') else index
    return None


def run_bag(argv: list[str]) -> int:
    """``ros2 bag ...``: call ``vaa_ros2cli.bag.main`` with the arguments after ``bag``."""
    try:
        module = importlib.import_module(BAG_MODULE)
    except ImportError as exc:
        missing = isinstance(exc, ModuleNotFoundError) and exc.name == BAG_MODULE
        reason = 'it is not installed yet' if missing else f'{type(exc).__name__}: {exc}'
        print(f'ros2 bag: not available ({BAG_MODULE} cannot be imported: {reason})',
              file=sys.stderr)
        return 1
    return int(module.main(list(argv)) or 0)


def main(argv: Sequence[str] | None = None) -> int:
    """Run one ``ros2`` command line; returns the exit code."""
    argv = list(sys.argv[1:] if argv is None else argv)
    index = _command_index(argv)
    global_options = argv[:index] if index is not None else argv
    if '--use-python-default-buffering' not in global_options and hasattr(sys.stdout,
                                                                          'reconfigure'):
        # ros2cli forces line buffering so that piped output appears line by line.
        sys.stdout.reconfigure(line_buffering=True)
    if index is not None and argv[index] == 'bag':
        try:
            return run_bag(argv[index + 1:])
        except KeyboardInterrupt:
            return 130
    parser = build_parser()
    args = parser.parse_args(argv)
    if args.command is None:
        parser.print_help()
        return 0
    if getattr(args, 'verb', None) is None:
        args.command_parser.print_help()
        return 0
    module_name, function_name = args.handler.split(':')
    try:
        module = importlib.import_module(f'vaa_ros2cli.{module_name}')
        return int(getattr(module, function_name)(args) or 0)
    except CliError as exc:
        print(str(exc), file=sys.stderr)
        return 1
    except KeyboardInterrupt:
        return 130
    except BrokenPipeError:  # e.g. `ros2 topic echo /x | head -3`
        os.dup2(os.open(os.devnull, os.O_WRONLY), sys.stdout.fileno())
        return 0


if __name__ == '__main__':
    sys.exit(main())
