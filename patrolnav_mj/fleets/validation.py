"""A fleet's checks, run once before any simulation (``docs/fleet.md``).

Each robot must be acceptable on its own: the single-robot scenario with its start, path
and robot passes every check of :func:`~patrolnav_mj.scenarios.validation.validated_problem`
(named ``robots[i] (<name>)``). Then what only a fleet has: the ranges of ``[fleet]`` and
of each ``[[robots]]`` table (the schema's), no moving obstacle and no robot of its own
MJCF (not supported in a fleet yet: refused, never half-simulated), the robust rule (the
other robots are kept off by its barrier ``h``), the exact patrol speed
for robots that share ``[path]``, and every pair of starts at least ``rho_jk +
safety_buffer`` apart (:func:`controllers.fleet.members.resolve_fleet`).
"""

from __future__ import annotations

from controllers.fleet.members import Fleet, member_scenario, resolve_fleet
from controllers.scenario.config import Scenario
from controllers.scenario.motion_resolution import has_motion
from controllers.scenario.resolved import ResolvedScenario
from controllers.scenario.schema import range_problems
from controllers.support.errors import InputError
from patrolnav_mj.scenarios.validation import validated_problem


def validated_fleet(
    scenario: Scenario, *, avoidance: bool | None = None, source: str | None = None
) -> Fleet:
    """Check a fleet scenario and resolve every robot (module docstring).

    Raises:
      InputError: the first problem, one line naming the source, the robot and the key.
    """
    source = source or scenario.name
    if not scenario.robots:
        raise InputError(f"{source}: not a fleet: no [[robots]] table")
    for problem in range_problems(scenario.fleet, "fleet."):
        raise InputError(f"{source}: {problem}")
    for index, robot in enumerate(scenario.robots):
        for problem in range_problems(robot, f"robots[{index}]."):
            raise InputError(f"{source}: {problem}")
        own = robot.robot or scenario.robot
        if own.mjcf is not None:
            raise InputError(
                f"{source}: robots[{index}] ({robot.name}): robot.mjcf: a fleet's robots are "
                "the built-in robot (its sizes may differ); a robot of its own MJCF is not "
                "supported in a fleet yet"
            )
    if len(scenario.robots) > 1 and scenario.control.rule != "robust":
        raise InputError(
            f"{source}: control.rule: a fleet keeps its robots apart with the robust rule's "
            f'barrier (rule {scenario.control.rule!r} has none): use rule = "robust"'
        )
    if has_motion(scenario):
        raise InputError(
            f"{source}: obstacles: moving obstacles (motion) are not supported in a fleet yet"
        )

    def checked(index: int) -> ResolvedScenario:
        name = scenario.robots[index].name
        where = f"{source}: robots[{index}] ({name})"
        try:
            return validated_problem(
                member_scenario(scenario, index), avoidance=avoidance, source=where
            )
        except InputError as error:
            raise InputError(str(error)) from None

    try:
        return resolve_fleet(scenario, avoidance=avoidance, resolve_member=checked)
    except InputError as error:
        text = str(error)
        raise InputError(text if text.startswith(source) else f"{source}: {text}") from None
