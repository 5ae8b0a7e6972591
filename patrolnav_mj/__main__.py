"""``python -m patrolnav_mj`` runs the ``patrolnav`` command line."""

import sys

from patrolnav_mj.cli import main

sys.exit(main())
