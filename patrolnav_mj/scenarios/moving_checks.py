"""``validate`` for scenes with moving obstacles: the guarantee's assumptions as inequalities.

The argument (``docs/safety.md``, "Moving obstacles") keeps the kept set ``{h <= 1}``
invariant while the obstacles move, by feeding ``dh/dt`` forward in the barrier
filter. It needs, for every moving ``W_i`` (``v_i``: the fastest its kept-set edge
moves, :meth:`~controllers.geometry.moving_obstacles.MovingEllipse.edge_speed`;
``v_top``: the rollout's command cap ``SPEED_CAP_FRACTION r w_max``, or
``[control] speed_limit``; ``T``: the control period):

1. ``v_i <= SPEED_SHARE v_top``: the robot can outrun the obstacle's edge with room to
   spare for the patrol and the turn (the correction along ``grad h`` asks at most
   ``v_i`` of the robot's speed where one obstacle dominates ``h``);
2. ``(v_i + v_top) T <= buffer``: between two commands the gap between the robot and
   the obstacle closes by less than the buffer (a command held for ``T`` cannot cross it);
3. the robust rule (``rule = "rule14"`` has no guarantee for moving obstacles);
4. the robot (MuJoCo: :func:`robot_moving_problem`, with the braking governor's wheel
   acceleration ``alpha``): ``(v_i + v_top) T + v_i^2 / (2 a) <= buffer``, ``a = r alpha
   min(1, l / (b/2))``: a robot at rest (or running along the edge) that must start
   moving away at the obstacle's normal speed loses at most ``v_i^2 / (2 a)`` of the
   buffer while it speeds up (``a``: the slower of ``P``'s acceleration along the
   heading, ``r alpha``, and across it, ``l r alpha / (b/2)``);
5. the robot again: ``v_i <= SPEED_SHARE s_side``, ``s_side = min(l omega_max, l r w_top /
   (b/2))`` (:func:`sideways_speed`): ``P`` must be able to leave in any direction, and
   across the heading it moves at most ``l omega`` (the heading is not the law's to
   choose: an obstacle that comes from the side of a robot facing the path closes in
   faster than a point offset by ``l`` can move away).

Each refusal is one line naming the key, the inequality, the value and the value that
would satisfy it. Assumption 1 and the path's kept-set check apply to the static
obstacles only: a moving obstacle may cross the path (the guarantee is safety; the
patrol is interrupted while it blocks the path, which is not claimed).
"""

from __future__ import annotations

import math

from controllers.scenario.config import ObstacleConfig
from controllers.scenario.motion_resolution import config_motion, placed_config
from controllers.scenario.resolved import ResolvedScenario
from controllers.support.errors import InputError

TIMED_LAWS = ("paper", "gvf-cbf", "gvf")
"""The laws that run among moving obstacles (``gvf`` ignores every obstacle anyway)."""

SPEED_SHARE = 0.5
"""Inequality 1: a moving obstacle's edge at most this share of the robot's top speed."""

SPEED_CAP_FRACTION = 0.75
"""The rollout's command cap as a share of ``r w_max``
(:data:`patrolnav_mj.mujoco.governor_setup.SPEED_CAP_FRACTION`, tested equal)."""

PHYSICS_TIMESTEP_S = 0.002
"""The MJCF's timestep (``models/robot.xml``): the control period without a control rate."""


def robot_top_speed(problem: ResolvedScenario) -> float:
    """``v_top`` (m/s): the command cap of the rollout."""
    scenario = problem.scenario
    top = SPEED_CAP_FRACTION * scenario.robot.max_speed
    if scenario.control.speed_limit is not None:
        top = min(top, scenario.control.speed_limit)
    return top


def control_period(problem: ResolvedScenario) -> float:
    """``T`` (s): ``1 / control_rate_hz``, or the physics timestep."""
    rate = problem.scenario.control.control_rate_hz
    return PHYSICS_TIMESTEP_S if rate is None else max(PHYSICS_TIMESTEP_S, 1.0 / rate)


def moving_problems(problem: ResolvedScenario) -> list[str]:
    """Every inequality of the module docstring the scene breaks, one line each (keys named)."""
    if not problem.moving:
        return []
    scenario = problem.scenario
    control = scenario.control
    reasons = []
    if control.rule != "robust" and control.law == "paper":
        reasons.append(
            f'control.rule: moving obstacles need rule = "robust" (got {control.rule!r}): '
            "rule (14) alone has no guarantee when an obstacle moves"
        )
    if control.law not in TIMED_LAWS:
        reasons.append(
            f"control.law: {control.law!r} has no time-varying barrier (among moving obstacles: "
            f"{', '.join(TIMED_LAWS)})"
        )
    buffer = control.safety_buffer
    top = robot_top_speed(problem)
    period = control_period(problem)
    for index, moving in enumerate(problem.motions):
        if not moving.moves:
            continue
        where = f"obstacles[{index}] ({moving.name}).motion"
        speed = moving.edge_speed(buffer)
        bound = SPEED_SHARE * top
        if speed > bound:
            reasons.append(
                f"{where}: the obstacle's edge moves at up to {speed:.4g} m/s; the guarantee "
                f"needs edge speed <= {SPEED_SHARE:g} x the robot's top speed {top:.4g} m/s = "
                f"{bound:.4g} m/s (a motion at most {bound:.4g} m/s would satisfy it)"
            )
            continue
        gap = (speed + top) * period
        if gap > buffer:
            rate = (speed + top) / buffer
            reasons.append(
                f"control.safety_buffer: (edge speed {speed:.4g} + robot {top:.4g} m/s) x "
                f"control period {period:.4g} s = {gap:.4g} m > buffer {buffer:g} m for "
                f"{where}; a buffer >= {gap:.4g} m or control_rate_hz >= {rate:.4g} would "
                "satisfy it"
            )
    return reasons


def check_moving(problem: ResolvedScenario, source: str) -> None:
    """Refuse a moving scene the guarantee does not cover (the first inequality broken)."""
    reasons = moving_problems(problem)
    if reasons:
        raise InputError(f"{source}: {reasons[0]}")


def placed_entry(obstacle: ObstacleConfig, where: str) -> ObstacleConfig:
    """An obstacle entry's motion checked (one line naming the key); its centre placed.

    A ``circle`` or ``polyline`` motion gives the centre at ``t = 0`` (a ``center`` key
    must agree with it); the other motions keep the entry's own centre.
    """
    if obstacle.motion is None:
        return obstacle
    try:
        origin = obstacle.center or (0.0, 0.0)
        config_motion(obstacle.motion, origin)
        return placed_config(obstacle)
    except InputError as error:
        raise InputError(f"{where}: {error}") from None


def robot_moving_problem(
    problem: ResolvedScenario,
    wheel_accel: float,
    max_yaw_rate: float = math.inf,
    max_wheel_speed: float = math.inf,
) -> str | None:
    """Inequalities 4 and 5 of the module docstring for the robot; ``None`` when all hold.

    ``wheel_accel``: ``alpha`` (rad/s^2); ``max_yaw_rate``: ``omega_max`` (rad/s) and
    ``max_wheel_speed``: ``w_top`` (rad/s), the braking governor's limits. Else one line
    naming the key and the value that would satisfy it.
    """
    if not problem.moving or wheel_accel <= 0:
        return None
    control = problem.scenario.control
    robot = problem.scenario.robot
    top = robot_top_speed(problem)
    period = control_period(problem)
    sideways = sideways_speed(
        robot.offset, robot.wheel_radius, 0.5 * robot.track_width, max_yaw_rate, max_wheel_speed
    )
    accel = robot.wheel_radius * wheel_accel * min(1.0, robot.offset / (0.5 * robot.track_width))
    for index, moving in enumerate(problem.motions):
        if not moving.moves:
            continue
        where = f"obstacles[{index}] ({moving.name}).motion"
        speed = moving.edge_speed(control.safety_buffer)
        bound = SPEED_SHARE * sideways
        if speed > bound:
            return (
                f"{where}: the obstacle's edge moves at up to {speed:.4g} m/s; the robot moves "
                f"its controlled point sideways at most {sideways:.4g} m/s (offset "
                f"{robot.offset:g} m x yaw rate {max_yaw_rate:.4g} rad/s, or the wheels' limit), "
                f"and the guarantee needs edge speed <= {SPEED_SHARE:g} x that = {bound:.4g} m/s "
                f"(a motion at most {bound:.4g} m/s, or a larger robot.offset, would "
                "satisfy it)"
            )
        need = (speed + top) * period + speed * speed / (2.0 * accel)
        if need > control.safety_buffer:
            return (
                f"control.safety_buffer: {control.safety_buffer:g} m is too small for "
                f"obstacles[{index}] ({moving.name}): the robot needs (edge speed {speed:.4g} + "
                f"{top:.4g} m/s) x {period:.4g} s + {speed:.4g}^2 / (2 x {accel:.4g} m/s^2) = "
                f"{need:.4g} m to start moving away from it (a safety_buffer >= {need:.4g} m "
                "would satisfy it)"
            )
    return None


def sideways_speed(
    offset: float, wheel_radius: float, half_track: float, max_yaw_rate: float, wheel_top: float
) -> float:
    """The fastest the controlled point moves perpendicular to the heading (m/s).

    ``P`` is ``offset`` ahead of the axle, so a turn at ``omega`` moves it sideways at
    ``l omega``; turning in place, the wheels run at ``+- b omega / r``. Hence
    ``min(l omega_max, l r w_top / b)``: the speed ``P`` can leave an obstacle at in the
    worst direction (the heading is not the law's to choose).
    """
    return min(offset * max_yaw_rate, offset * wheel_radius * wheel_top / half_track)


class MovingObstaclesNote(UserWarning):
    """A scene with moving obstacles was accepted: what its guarantee covers (one note line)."""


def note_moving(problem: ResolvedScenario, source: str) -> None:
    """Say, once per accepted moving scene, that the robot's safety there is measured only.

    The point model keeps the buffer from every moving ``W_i`` (``docs/safety.md``, "Moving
    obstacles"); the MuJoCo robot's braking argument does not survive a moving obstacle,
    and its clearance is measured, not proven (``python -m bench.moving``: 0 contacts in 449
    runs of our family and 25 of the independent one, 1 entry there). A run still reports
    any contact (exit 3).
    """
    import warnings

    if not problem.moving:
        return
    count = sum(1 for motion in problem.motions if motion.moves)
    warnings.warn(
        MovingObstaclesNote(
            f"{source}: {count} moving obstacle(s): the point model keeps the safety buffer "
            "from them; the MuJoCo robot's clearance among them is measured, not proven "
            "(0 contacts in 474 generated runs, 1 entry into a W_i; docs/safety.md, "
            "'Moving obstacles')"
        ),
        stacklevel=3,
    )
