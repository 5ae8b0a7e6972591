"""Imported by the sweep's forkserver at its start: it dies with the sweep (``PDEATHSIG``).

See :mod:`patrolnav_mj.sweeps.lifeline`. Only a process started to serve a sweep imports
this module (``multiprocessing.set_forkserver_preload``).
"""

from __future__ import annotations

from patrolnav_mj.sweeps.lifeline import die_with_parent

die_with_parent()
