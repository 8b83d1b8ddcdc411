"""``vaa report BAG -o DIR [--truth BAG]``: a self-contained HTML flight report (report.py)."""

from __future__ import annotations

import argparse
import shlex
import sys
import time
from pathlib import Path


def add_parser(sub: argparse._SubParsersAction) -> None:
    """Register ``vaa report``."""
    p = sub.add_parser(
        'report', help='one self-contained HTML page about a flight (summary, errors, figures)',
        description='Write DIR/index.html: the flight summary (duration, FSM states flown), '
                    'the vaa evaluate table when the bag has /sim/truth and an estimate, the '
                    'message rates and losses per topic, every vaa plot figure embedded as PNG '
                    '(no network needed to view it) and the command line that made it.',
        formatter_class=argparse.ArgumentDefaultsHelpFormatter)
    p.add_argument('bag', type=Path, metavar='BAG')
    p.add_argument('-o', '--output', type=Path, required=True, metavar='DIR',
                   help='directory for index.html (created; an existing index.html is replaced)')
    p.add_argument('--truth', type=Path, default=None, metavar='SIM_BAG',
                   help='bag with /sim/truth of the same flight (default: BAG itself)')
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    """Build the page and write it; one line on error."""
    import matplotlib

    matplotlib.use('Agg')
    from vaa_bag import BagError
    from vaa_tools.plot import PlotError
    from vaa_tools.report import build_report

    t0 = time.perf_counter()
    command = 'vaa ' + ' '.join(shlex.quote(a) for a in sys.argv[1:]) if sys.argv[1:] else ''
    try:
        page, skipped = build_report(args.bag, args.truth, command)
    except (PlotError, BagError) as exc:
        print(f'vaa report: error: {" ".join(str(exc).split())}', file=sys.stderr)
        return 1
    for name, reason in skipped.items():
        print(f'vaa report: {name} skipped: {reason}')
    path = args.output / 'index.html'
    try:
        args.output.mkdir(parents=True, exist_ok=True)
        path.write_text(page, encoding='utf-8')
    except OSError as exc:
        print(f'vaa report: error: cannot write {path}: {exc}', file=sys.stderr)
        return 1
    print(f'wrote {path} ({len(page) / 1e6:.1f} MB, {time.perf_counter() - t0:.1f} s)')
    return 0
