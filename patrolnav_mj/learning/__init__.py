"""Learning on the patrol task: a Gymnasium environment and the safety shield.

Importing this package registers ``patrolnav/Patrol-v0`` with Gymnasium (the entry
point :func:`patrolnav_mj.learning.registration.make_env`), so

    >>> import gymnasium
    >>> import patrolnav_mj.learning
    >>> env = gymnasium.make("patrolnav/Patrol-v0", scenario="paper-fig4", shield=True)

works; ``gymnasium.make("patrolnav_mj.learning:patrolnav/Patrol-v0", ...)`` imports it
by itself. The package also declares the ``gymnasium.envs`` entry point
(``pyproject.toml``) for Gymnasium releases that load plugins (0.26 - 0.29; 1.x
dropped plugin loading). ``docs/learning.md`` is the guide.

Modules, one job each: :mod:`.features` (observation, reward, cost),
:mod:`.scenes` (seeded scene draws), :mod:`.shield` (the shield), :mod:`.gym_env`
(the environment), :mod:`.dm_shield` (the shield for the dm_control environment),
:mod:`.policies` (the paper's law, a straight-to-path and a random policy),
:mod:`.registration` (``gymnasium.make`` / ``make_vec`` and the spec files).
"""

from __future__ import annotations

ENV_ID = "patrolnav/Patrol-v0"
"""The environment's Gymnasium id."""

ENTRY_POINT = "patrolnav_mj.learning.registration:make_env"
"""What ``gymnasium.make(ENV_ID)`` calls."""


def register_envs() -> None:
    """Register :data:`ENV_ID` with Gymnasium (idempotent; the plugin entry point's hook)."""
    import gymnasium

    if ENV_ID in gymnasium.registry:
        return
    gymnasium.register(id=ENV_ID, entry_point=ENTRY_POINT, disable_env_checker=False)


register_envs()
