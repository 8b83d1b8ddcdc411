"""``vaa plot BAG [-o DIR] [--truth BAG] [--only NAMES]``: flight figures as PNG (plot.py)."""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path


def add_parser(sub: argparse._SubParsersAction) -> None:
    """Register ``vaa plot``."""
    from vaa_tools.plot import FIGURES

    p = sub.add_parser(
        'plot', help="the paper's figures (Fig. 6-9) and more from a flight bag, as PNG",
        description='Read a flight bag (live recording, vaa sim or vaa replay output) and write '
                    'one PNG per figure the bag allows: ' + ', '.join(f.name for f in FIGURES)
                    + '. A figure whose topics are missing is skipped with one line naming '
                    'them. Time axes are seconds since the first message, with the FSM states '
                    'shaded; angles are Euler angles (ZYX); NED/FRD.',
        formatter_class=argparse.ArgumentDefaultsHelpFormatter)
    p.add_argument('bag', type=Path, metavar='BAG')
    p.add_argument('-o', '--output', type=Path, default=None,
                   help='directory for the PNG files (default: BAG_plots next to BAG)')
    p.add_argument('--truth', type=Path, default=None, metavar='SIM_BAG',
                   help='bag with /sim/truth of the same flight (default: BAG itself, if it '
                        'has it)')
    p.add_argument('--only', default=None, metavar='NAMES',
                   help='comma-separated figure names (default: all)')
    p.add_argument('--dpi', type=int, default=100, help='resolution of the PNG files')
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    """Load, draw, save; print what was written and what was skipped."""
    import matplotlib

    matplotlib.use('Agg')
    from vaa_tools.plot import FIGURES, PlotError, draw_all, load_flight, save
    from vaa_tools.progress import Progress

    only = None
    if args.only:
        only = {name.strip() for name in args.only.split(',') if name.strip()}
        unknown = only - {f.name for f in FIGURES}
        if unknown:
            print(f'vaa plot: error: unknown figure {", ".join(sorted(unknown))}; known: '
                  f'{", ".join(f.name for f in FIGURES)}', file=sys.stderr)
            return 2
    if not 20 <= args.dpi <= 600:
        print(f'vaa plot: error: --dpi {args.dpi} is outside [20, 600]', file=sys.stderr)
        return 2
    out_dir = args.output or args.bag.with_name(args.bag.name + '_plots')
    t0 = time.perf_counter()
    bar = Progress('vaa plot: reading', 1.0)
    try:
        flight = load_flight(args.bag, args.truth, progress=bar.update)
    except PlotError as exc:
        bar.close()
        print(f'vaa plot: error: {exc}', file=sys.stderr)
        return 1
    bar.update(1.0)
    bar.close()
    figures, skipped = draw_all(flight, only)
    for name, reason in skipped.items():
        print(f'vaa plot: {name} skipped: {reason}')
    try:
        paths = save(figures, out_dir, args.dpi)
    except OSError as exc:
        print(f'vaa plot: error: cannot write to {out_dir}: {exc}', file=sys.stderr)
        return 1
    for path in paths:
        print(f'wrote {path}')
    print(f'vaa plot: {len(paths)} figures, {len(skipped)} skipped, '
          f'{time.perf_counter() - t0:.1f} s')
    return 0 if paths else 1
