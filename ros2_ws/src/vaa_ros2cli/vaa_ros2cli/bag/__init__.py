"""``ros2 bag record|play|info|reindex`` for the pip environment, with rosbag2's Jazzy grammar.

The ``ros2`` dispatcher calls :func:`main` with the arguments after ``bag``;
``python -m vaa_ros2cli.bag ...`` runs it directly. ``vaa bag repair`` is
registered by :func:`add_vaa_parser`. Bags are rosbag2 directories
(metadata.yaml v9 + MCAP), written and read by :mod:`vaa_bag`.
Parsing is pure; ``record`` and ``play`` import their rclpy modules only when run.
"""

from __future__ import annotations

import argparse
import sys
from collections.abc import Sequence

from vaa_bag import BagError

#: rosbag2's default cache between the subscriptions and the writer [bytes].
DEFAULT_MAX_CACHE_SIZE = 100 * 1024 * 1024


def _positive_float(text: str) -> float:
    value = float(text)
    if not value > 0:
        raise argparse.ArgumentTypeError(f'must be > 0, got {text}')
    return value


def _non_negative_float(text: str) -> float:
    value = float(text)
    if not value >= 0:
        raise argparse.ArgumentTypeError(f'must be >= 0, got {text}')
    return value


def _non_negative_int(text: str) -> int:
    value = int(text)
    if value < 0:
        raise argparse.ArgumentTypeError(f'must be >= 0, got {text}')
    return value


def _add_record(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser(
        'record', help='record topics into a rosbag2 bag (MCAP)',
        description='Record topics into a rosbag2 bag directory (metadata.yaml version 9 and '
                    'MCAP files as rosbag2_storage_mcap writes them). Raw CDR bytes are '
                    'recorded, with receive/send times from the middleware. Nothing is lost '
                    'silently: received, written and lost messages are counted per topic, a '
                    'warning is printed while losing and a summary at the end. Ctrl-C (SIGINT) '
                    'or SIGTERM finish the bag cleanly; after a SIGKILL run `vaa bag repair`.',
        formatter_class=argparse.ArgumentDefaultsHelpFormatter)
    p.add_argument('topics_positional', nargs='*', default=[], metavar='Topic',
                   help='topics to record (same as --topics)')
    p.add_argument('--topics', nargs='+', default=[], metavar='Topic',
                   help='space-delimited list of topics to record')
    p.add_argument('-a', '--all', action='store_true',
                   help='record all topics (services are not supported here)')
    p.add_argument('--all-topics', action='store_true', help='record all topics')
    p.add_argument('-e', '--regex', default='',
                   help='record the topics matching this regular expression (search)')
    p.add_argument('-x', '--exclude-regex', default='',
                   help='exclude topics matching this regular expression')
    p.add_argument('--exclude-topics', nargs='+', default=[], metavar='Topic',
                   help='topics not to record')
    p.add_argument('--include-hidden-topics', action='store_true',
                   help='also record hidden topics (a name part starting with _)')
    p.add_argument('-o', '--output',
                   help='bag directory to create (default rosbag2_YYYY_MM_DD-HH_MM_SS)')
    p.add_argument('-s', '--storage', default='mcap', choices=['mcap'],
                   help='storage identifier')
    p.add_argument('-f', '--serialization-format', default='cdr', choices=['cdr'],
                   help='serialization format of the recorded messages')
    p.add_argument('-b', '--max-bag-size', type=_non_negative_int, default=0,
                   help='split the bag when a file reaches this size [bytes]; 0 = no split')
    p.add_argument('-d', '--max-bag-duration', type=_non_negative_float, default=0.0,
                   help='split the bag when a file spans this long [s]; 0 = no split')
    p.add_argument('--max-cache-size', type=_non_negative_int, default=DEFAULT_MAX_CACHE_SIZE,
                   help='bytes of received messages queued for the writer at most; beyond '
                        'it messages are dropped and counted as lost (0 = unbounded)')
    p.add_argument('--storage-preset-profile', default='none',
                   choices=['none', 'fastwrite', 'zstd_fast', 'zstd_small'],
                   help='MCAP writer preset: zstd_fast / zstd_small compress the chunks')
    p.add_argument('--storage-config-file',
                   help='YAML of MCAP writer options: chunkSize [bytes], compression '
                        '(None|Zstd)')
    p.add_argument('--compression-mode', default='none', choices=['none', 'file', 'message'],
                   help='rosbag2 compression: file compresses each finished file whole')
    p.add_argument('--compression-format', default='', choices=['', 'zstd'],
                   help='rosbag2 compression format (with --compression-mode)')
    p.add_argument('-p', '--polling-interval', type=_non_negative_int, default=100,
                   help='topic discovery period [ms]')
    p.add_argument('--no-discovery', action='store_true',
                   help='only subscribe to the topics present at startup')
    p.add_argument('--use-sim-time', action='store_true',
                   help='log times from /clock instead of the receive time')
    p.add_argument('--node-name', default='rosbag2_recorder', help='name of the recorder node')
    p.add_argument('--custom-data', nargs='+', default=[], metavar='KEY=VALUE',
                   help='custom_data entries stored in metadata.yaml')
    p.add_argument('--flush-interval', type=_non_negative_float, default=1.0,
                   help='(vaa) close the open MCAP chunk at least this often [s], so a killed '
                        'recorder loses at most this much; 0 = only full chunks')
    p.set_defaults(func=_run_record)


def _add_play(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser(
        'play', help='play back a rosbag2 bag',
        description='Publish the messages of a bag (raw CDR bytes) at the times they were '
                    'logged, with the QoS the publishers offered when they were recorded. '
                    'Prints the timing error (actual minus scheduled publish time) at the end.',
        formatter_class=argparse.ArgumentDefaultsHelpFormatter)
    p.add_argument('bag_path', help='bag directory or .mcap file')
    p.add_argument('-s', '--storage', default='mcap', choices=['mcap'],
                   help='storage identifier')
    p.add_argument('-r', '--rate', type=_positive_float, default=1.0,
                   help='rate at which to play back messages (2.0 = twice as fast)')
    p.add_argument('--topics', nargs='+', default=[], metavar='Topic',
                   help='play only these topics')
    p.add_argument('-e', '--regex', default='', help='play only topics matching this expression')
    p.add_argument('-x', '--exclude-regex', default='',
                   help='do not play topics matching this expression')
    p.add_argument('--exclude-topics', nargs='+', default=[], metavar='Topic',
                   help='topics not to play')
    p.add_argument('--qos-profile-overrides-path',
                   help='YAML {topic: {reliability, durability, history, depth}} overriding '
                        'the recorded QoS')
    p.add_argument('-l', '--loop', action='store_true', help='play the bag again and again')
    p.add_argument('-m', '--remap', nargs='+', default=[], metavar='FROM:=TO',
                   help='topic remapping rules')
    p.add_argument('--clock', type=_positive_float, nargs='?', const=40.0, default=0.0,
                   metavar='HZ',
                   help='publish rosgraph_msgs/Clock on /clock at this rate (40 Hz if no '
                        'value); default: not published')
    p.add_argument('-d', '--delay', type=_non_negative_float, default=0.0,
                   help='wait this long after creating the publishers before playing [s]')
    p.add_argument('--playback-duration', type=float, default=-1.0,
                   help='play at most this much bag time [s]; negative = all')
    p.add_argument('--start-offset', type=_non_negative_float, default=0.0,
                   help='start this far into the bag [s]')
    p.add_argument('-w', '--wait-for-all-acked', type=int, default=2000, metavar='TIMEOUT',
                   help='at the end, wait up to this long [ms] for reliable subscribers to '
                        'acknowledge every message; negative = do not wait')
    p.add_argument('--read-ahead-queue-size', type=_non_negative_int, default=1000,
                   help='messages read ahead of playback (a bag over 256 MiB; smaller ones '
                        'are loaded whole)')
    p.add_argument('--disable-keyboard-controls', action='store_true',
                   help='accepted for compatibility (there are no keyboard controls)')
    p.add_argument('--spin-window', type=_non_negative_float, default=1.0,
                   help='(vaa) busy-wait this long before each message instead of sleeping '
                        '[ms]: timing precision against CPU')
    p.set_defaults(func=_run_play)


def _add_info(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser(
        'info', help='print the summary of a bag',
        description='Print the summary of a bag (files, size, duration, start and end, topics '
                    'with types and counts) in the layout of rosbag2 on Jazzy.')
    p.add_argument('bag_path', help='bag directory or .mcap file')
    p.add_argument('-s', '--storage', default='mcap', choices=['mcap'],
                   help='storage identifier')
    p.add_argument('-t', '--topic-name', action='store_true', help='print only topic names')
    p.add_argument('-v', '--verbose', action='store_true',
                   help='add the size contribution of each topic (reads the whole bag)')
    p.add_argument('--sort', default='name', choices=['name', 'type', 'count'],
                   help='order of the topic lines')
    p.set_defaults(func=_run_info)


def _add_repair_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument('bag_directory', help='the bag directory')
    p.add_argument('--dry-run', action='store_true', help='report only; write nothing')
    p.add_argument('--keep-damaged', action='store_true',
                   help='keep each damaged original file as <file>.damaged')
    p.set_defaults(func=_run_repair)


_REPAIR_DESCRIPTION = (
    'Make a bag readable again after its recorder was killed (SIGKILL, crash, full disk): '
    'every MCAP file of the directory is read front to back; complete files are kept, '
    'damaged ones are rewritten as valid MCAP files holding every complete chunk (same '
    'channels, QoS metadata, times and sequence numbers); then metadata.yaml is '
    'regenerated. Prints what each file held and how many messages were recovered.')


def build_parser(prog: str = 'ros2 bag') -> argparse.ArgumentParser:
    """Build the parser of ``ros2 bag`` and its verbs."""
    parser = argparse.ArgumentParser(
        prog=prog, description='Various rosbag related sub-commands (rosbag2 subset: MCAP '
                               'storage, metadata version 9).')
    sub = parser.add_subparsers(dest='verb', metavar='Call `ros2 bag <command> -h` for more '
                                                     'detailed usage.')
    sub.required = True
    _add_info(sub)
    _add_play(sub)
    _add_record(sub)
    p = sub.add_parser('reindex', help='regenerate metadata.yaml (and repair damaged files)',
                       description=_REPAIR_DESCRIPTION)
    p.add_argument('-s', '--storage', default='mcap', choices=['mcap'],
                   help='storage identifier')
    _add_repair_arguments(p)
    return parser


def add_vaa_parser(sub: argparse._SubParsersAction) -> None:
    """Register ``vaa bag`` (and ``vaa bag repair``) on the ``vaa`` command's subparsers."""
    p = sub.add_parser('bag', help='bag tools (vaa bag repair)',
                       description='Bag tools of the project (rosbag2 directories, MCAP).')
    verbs = p.add_subparsers(dest='bag_verb', metavar='VERB')
    verbs.required = True
    repair = verbs.add_parser('repair', help='recover a bag left by a killed recorder',
                              description=_REPAIR_DESCRIPTION)
    _add_repair_arguments(repair)


def _fail(args: argparse.Namespace, message: str) -> int:
    prog = 'vaa bag repair' if getattr(args, 'bag_verb', None) else f'ros2 bag {args.verb}'
    print(f'{prog}: error: {message}', file=sys.stderr)
    return 1


def _run_record(args: argparse.Namespace) -> int:
    from vaa_ros2cli.bag import ros_record

    return ros_record.run(args)


def _run_play(args: argparse.Namespace) -> int:
    from vaa_ros2cli.bag import ros_play

    return ros_play.run(args)


def _run_info(args: argparse.Namespace) -> int:
    from vaa_bag import summarize, topic_sizes
    from vaa_ros2cli.bag.info import format_info, format_topic_names

    bag = summarize(args.bag_path)
    if args.topic_name:
        sys.stdout.write(format_topic_names(bag.info, args.sort))
        return 0
    sizes = topic_sizes(args.bag_path) if args.verbose else None
    print(format_info(bag.info, bag.bag_size, sizes, args.sort))
    return 0


def _run_repair(args: argparse.Namespace) -> int:
    from vaa_ros2cli.bag.repair import repair_bag

    report = repair_bag(args.bag_directory, dry_run=args.dry_run,
                        keep_damaged=args.keep_damaged)
    print('\n'.join(report.lines()))
    return 0 if report.metadata is not None else 1


def run(args: argparse.Namespace) -> int:
    """Run a parsed ``ros2 bag`` / ``vaa bag`` command; errors become one line on stderr.

    Returns:
        The exit code (0 success, 1 failure).
    """
    try:
        return int(args.func(args))
    except (BagError, ValueError, OSError) as exc:
        return _fail(args, ' '.join(str(exc).split()) or type(exc).__name__)


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point of ``ros2 bag``: parse ``argv`` (the arguments after ``bag``) and run.

    Returns:
        The process exit code (argparse errors exit with 2).
    """
    args = build_parser().parse_args(argv)
    return run(args)
