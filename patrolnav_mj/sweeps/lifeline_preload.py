"""Imported by the sweep's forkserver at its start: it dies with the sweep (``PDEATHSIG``).

See :mod:`patrolnav_mj.sweeps.lifeline`. Only a process started to serve a sweep imports
this module (``multiprocessing.set_forkserver_preload``). It also imports what every
worker needs (the engine, the validation, the rollout),
so that each worker forked from it starts with them imported instead of importing them
itself (a fresh process takes about 1.8 s to import them on a loaded 2-core machine).
"""

from __future__ import annotations

from patrolnav_mj.sweeps.lifeline import die_with_parent

die_with_parent()

import patrolnav_mj.mujoco.rollout  # noqa: E402  (imported once, forked many times)
import patrolnav_mj.scenarios.validation  # noqa: E402
import patrolnav_mj.sweeps.engine  # noqa: E402, F401
