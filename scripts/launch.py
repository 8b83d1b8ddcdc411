#!/usr/bin/env python3
"""Start a node graph file (e.g. graphs/sim.yaml); see ``--help`` and docs/LAUNCH.md.

A thin wrapper: the launcher is the ``vaa_launch`` package (run inside ``source scripts/env.sh``).
"""

import sys

try:
    from vaa_launch.cli import main
except ImportError as error:
    sys.exit(f'launch.py: error: cannot import vaa_launch ({error}); run: source scripts/env.sh')

if __name__ == '__main__':
    sys.exit(main())
