#!/usr/bin/env python3
"""Start a node graph file (e.g. graphs/sim.yaml); see ``--help`` and docs/LAUNCH.md.

A thin wrapper: the launcher is ``vaa_tools.launcher`` (run inside ``source scripts/env.sh``).
"""

import sys

try:
    from vaa_tools.launcher import main
except ImportError as error:
    sys.exit(f'launch.py: error: cannot import vaa_tools ({error}); run: source scripts/env.sh')

if __name__ == '__main__':
    sys.exit(main())
