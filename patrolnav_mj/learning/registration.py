"""The factories Gymnasium calls: ``gymnasium.make`` and ``gymnasium.make_vec`` of Patrol-v0.

This module sits above the sweeps (``docs/design.md``): it reads a sweep
specification (a file, its TOML text, or a parsed
:class:`~patrolnav_mj.sweeps.spec.SweepSpec`) into the plan whose runs the
environment's resets draw (:mod:`patrolnav_mj.learning.scenes`).
"""

from __future__ import annotations

import os
from pathlib import Path
from typing import Any

import gymnasium

from controllers.support.errors import InputError
from patrolnav_mj.learning import ENV_ID
from patrolnav_mj.learning.gym_env import PatrolEnv
from patrolnav_mj.learning.scenes import SceneSampler
from patrolnav_mj.sweeps.expand import Plan, expand
from patrolnav_mj.sweeps.spec import SweepSpec, load_spec, parse_spec

Randomize = SweepSpec | SceneSampler | str | os.PathLike[str] | None
"""What ``randomize=`` accepts: a spec file, spec text, a parsed spec or a plan."""


def sweep_plan(randomize: Randomize) -> SceneSampler | None:
    """The plan of ``randomize`` (``None`` stays ``None``).

    A string with a newline or an ``=`` is spec text; any other string or path names a
    spec file. Raises :class:`InputError` (one line) for a bad spec, a folder-mode spec
    (scenario files, no distributions) or anything else.
    """
    if randomize is None:
        return None
    if isinstance(randomize, Plan):
        return randomize
    spec: SweepSpec
    if isinstance(randomize, SweepSpec):
        spec = randomize
    elif isinstance(randomize, str) and ("\n" in randomize or "=" in randomize):
        spec = parse_spec(randomize, source="randomize")
    elif isinstance(randomize, str | os.PathLike):
        spec = load_spec(Path(randomize))
    else:
        raise InputError(
            f"randomize must be a sweep spec file, its TOML text or a SweepSpec, not "
            f"{type(randomize).__name__}"
        )
    if spec.scenarios is not None:
        raise InputError(f"{spec.source}: randomize: a folder of scenarios has no distributions")
    return expand(spec)


def make_env(scenario: Any = None, *, randomize: Randomize = None, **kwargs: Any) -> PatrolEnv:
    """``gymnasium.make(ENV_ID, ...)``: a :class:`PatrolEnv` (``randomize`` read here).

    ``scenario`` defaults to the spec's base scenario when ``randomize`` is given, else
    to ``paper-fig4``.
    """
    plan = sweep_plan(randomize)
    if scenario is None:
        base = getattr(plan, "base", None)
        scenario = base if base is not None else "paper-fig4"
    return PatrolEnv(scenario, randomize=plan, **kwargs)


def make_vector(
    num_envs: int, *, vectorization_mode: str = "sync", **kwargs: Any
) -> gymnasium.vector.VectorEnv:
    """``num_envs`` copies in one vector env (``"sync"``: one process; ``"async"``: one each).

    The copies draw their scenes with the seeds ``seed, seed + 1, ...`` of ``reset(seed)``.
    """
    if isinstance(num_envs, bool) or not isinstance(num_envs, int) or num_envs < 1:
        raise InputError(f"num_envs must be a positive integer, not {num_envs!r}")
    if vectorization_mode not in ("sync", "async"):
        raise InputError(
            f"vectorization_mode must be 'sync' or 'async', not {vectorization_mode!r}"
        )
    return gymnasium.make_vec(
        ENV_ID, num_envs=num_envs, vectorization_mode=vectorization_mode, **kwargs
    )
