"""A fleet resolved: each robot's own problem, the pairs' C-space discs, the shared loop.

Robot ``j`` is the scenario with its start, its robot and its path (``[[robots]]``,
``docs/fleet.md``), resolved on its own (:func:`~controllers.scenario.resolved.resolve`:
its C-space obstacles are grown by its own reach). Every other robot ``k`` is, for ``j``,
a disc around ``k``'s controlled point ``P_k`` of radius

    rho_jk = reach_j + reach_k + max(margin_j, margin_k)

(``reach = R + l``: the body lies within it of ``P``), so ``|P_j - P_k| > rho_jk`` keeps
the two bodies apart. The robots without a path of their own share ``[path]``; with two
or more, they spread out along its loop (:mod:`controllers.fleet.phase`). A scenario
without ``[[robots]]`` is a fleet of one: its member is the scenario itself. Units: m.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass, replace

import numpy as np

from controllers.fleet.phase import LoopTable, star_loop, traced_loop
from controllers.scenario.config import ObstacleConfig, Scenario, StartConfig
from controllers.scenario.resolved import ResolvedScenario, resolve
from controllers.support.errors import InputError

TRACE_STEP_SHARE = 1.0 / 400
"""The tracing step of a polynomial loop, as a share of the scene's size."""


@dataclass(frozen=True)
class FleetMember:
    """One robot of a fleet.

    Attributes:
      name: its name (``r0``, ``r1``, ... by default).
      problem: its own resolved scenario (start, robot, path, the static obstacles).
      shared: it patrols the shared ``[path]`` (and keeps its slot there).
    """

    name: str
    problem: ResolvedScenario
    shared: bool

    @property
    def reach(self) -> float:
        """``R + l`` (m): its body lies within this of ``P``."""
        return self.problem.scenario.robot.reach

    @property
    def margin(self) -> float:
        """Its ``[robot] margin`` (m)."""
        return self.problem.scenario.robot.margin


@dataclass(frozen=True)
class Fleet:
    """The robots of one scenario (module docstring).

    Attributes:
      scenario: the scenario.
      members: one per robot, in the order of ``[[robots]]``.
      loop: the shared path's loop when two or more robots share it, else ``None``.
    """

    scenario: Scenario
    members: tuple[FleetMember, ...]
    loop: LoopTable | None

    @property
    def size(self) -> int:
        """``N``."""
        return len(self.members)

    @property
    def names(self) -> tuple[str, ...]:
        """The robots' names."""
        return tuple(m.name for m in self.members)

    @property
    def shared(self) -> np.ndarray:
        """``(N,)`` whether each robot patrols the shared path."""
        return np.array([m.shared for m in self.members])

    def pair_radius(self, j: int, k: int) -> float:
        """``rho_jk`` (m): robot ``k``'s disc around ``P_k`` as robot ``j`` avoids it."""
        a, b = self.members[j], self.members[k]
        return a.reach + b.reach + max(a.margin, b.margin)

    def radii(self) -> np.ndarray:
        """``(N, N)`` of :meth:`pair_radius` (0 on the diagonal)."""
        n = self.size
        out = np.zeros((n, n))
        for j in range(n):
            for k in range(n):
                if j != k:
                    out[j, k] = self.pair_radius(j, k)
        return out

    def starts(self) -> np.ndarray:
        """``(N, 2)``: each robot's controlled point at ``t = 0``."""
        return np.array([m.problem.start_point for m in self.members], dtype=float)

    def headings(self) -> np.ndarray:
        """``(N,)`` rad: each robot's heading at ``t = 0``."""
        return np.array([m.problem.start_heading for m in self.members])


def member_scenario(scenario: Scenario, index: int) -> Scenario:
    """Robot ``index`` of ``scenario.robots`` as a single-robot scenario.

    A robot of other sizes than ``[robot]`` avoids the same physical obstacles: a C-space
    obstacle of the file (C-space for ``[robot]``) becomes its physical shape
    (:func:`physical_configs`), which its own reach grows.
    """
    robot = scenario.robots[index]
    own = robot.robot or scenario.robot
    obstacles = scenario.obstacles
    if own != scenario.robot and any(o.space != "physical" for o in obstacles):
        obstacles = physical_configs(scenario)
    return replace(
        scenario,
        name=f"{scenario.name}.{robot.name}"[:80],
        start=StartConfig(robot.x, robot.y, robot.theta_deg),
        robot=own,
        path=robot.path or scenario.path,
        obstacles=obstacles,
        robots=(),
    )


def physical_configs(scenario: Scenario) -> tuple[ObstacleConfig, ...]:
    """The scenario's obstacles as their physical shapes (for ``[robot]``'s reach)."""
    base = resolve(replace(scenario, robots=()))
    configs = []
    for config, shape in zip(scenario.obstacles, base.physical_obstacles, strict=True):
        a, b, angle = shape.semi_axes()
        configs.append(
            ObstacleConfig(
                name=config.name,
                center=(float(shape.center[0]), float(shape.center[1])),
                semi_axes=(float(a), float(b)),
                angle_deg=math.degrees(angle),
                space="physical",
            )
        )
    return tuple(configs)


def resolve_fleet(
    scenario: Scenario,
    *,
    avoidance: bool | None = None,
    resolve_member: Callable[[int], ResolvedScenario] | None = None,
) -> Fleet:
    """Each robot's problem, the shared loop (module docstring).

    ``resolve_member(i)``: robot ``i``'s problem (default: :func:`member_scenario`
    resolved; validation passes its checked one).

    Raises:
      InputError: a robot's path or obstacles cannot be built, two robots start within
        their disc and buffer, or a shared loop without the exact patrol speed.
    """
    if not scenario.robots:
        member = FleetMember("r0", resolve(scenario, avoidance=avoidance), True)
        return Fleet(scenario, (member,), None)

    def default(index: int) -> ResolvedScenario:
        try:
            return resolve(member_scenario(scenario, index), avoidance=avoidance)
        except InputError as error:
            name = scenario.robots[index].name
            raise InputError(f"robots[{index}] ({name}): {error}") from None

    members = []
    for index, robot in enumerate(scenario.robots):
        problem = (resolve_member or default)(index)
        members.append(FleetMember(str(robot.name), problem, robot.path is None))
    fleet = Fleet(scenario, tuple(members), None)
    _check_starts(fleet)
    sharing = [m for m in fleet.members if m.shared]
    if len(sharing) < 2:
        return fleet
    if scenario.control.speed is None:
        raise InputError(
            "control.speed: robots that share [path] keep their spacing at the exact patrol "
            "speed: give [control] speed (m/s) instead of u_p"
        )
    return replace(fleet, loop=shared_loop(sharing[0].problem))


def shared_loop(problem: ResolvedScenario) -> LoopTable:
    """The loop of ``problem``'s path in its patrol direction (:mod:`controllers.fleet.phase`)."""
    program = problem.field.program
    sign = 1.0 if (problem.field.speed or problem.field.u_p) > 0 else -1.0

    def g(points: np.ndarray) -> np.ndarray:
        return sign * np.asarray(program.compiled(np.atleast_2d(points)))[:, 2:4]

    if problem.curve is not None:
        return star_loop(problem.curve, g)
    start = problem.start_point
    size = max(1.0, math.hypot(*start))
    return traced_loop(problem.geometry, g, start, size * TRACE_STEP_SHARE)


def _check_starts(fleet: Fleet) -> None:
    """Two robots must start at least their disc and the buffer apart."""
    starts = fleet.starts()
    for j in range(fleet.size):
        buffer = fleet.members[j].problem.scenario.control.safety_buffer
        for k in range(j + 1, fleet.size):
            gap = math.hypot(*(starts[j] - starts[k])) - fleet.pair_radius(j, k)
            if gap < buffer * (1.0 - 1e-9):
                names = fleet.members[j].name, fleet.members[k].name
                raise InputError(
                    f"robots: {names[0]} and {names[1]} start {gap + fleet.pair_radius(j, k):.3g} "
                    f"m apart, closer than their disc {fleet.pair_radius(j, k):.3g} m and the "
                    f"safety buffer {buffer:g} m (their bodies could touch before they part)"
                )
