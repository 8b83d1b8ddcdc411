"""``python -m vaa_ros2cli.bag record|play|info|reindex ...`` (what ``ros2 bag`` runs)."""

import sys

from vaa_ros2cli.bag import main

if __name__ == '__main__':
    sys.exit(main())
