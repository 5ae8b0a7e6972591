"""``python -m patrolnav_mj`` runs the ``patrolnav`` command line."""

import sys

from patrolnav_mj.cli import main

if __name__ == "__main__":
    sys.exit(main())
