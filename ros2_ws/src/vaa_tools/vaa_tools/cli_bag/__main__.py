"""``python -m vaa_tools.cli_bag record|play|info|reindex ...`` (what ``ros2 bag`` runs)."""

import sys

from vaa_tools.cli_bag import main

if __name__ == '__main__':
    sys.exit(main())
