"""Moving obstacles in the MuJoCo scene: one mocap body each, moved every physics step.

In a scene with a moving obstacle (:attr:`ResolvedScenario.moving`) every obstacle that
moves gets its own mocap body (named ``names.obstacle_geom(name) + "_body"``) holding its
prism and its C-space band, both at the body's origin; the body is placed at the
obstacle's centre and turned by its rotation at each step (:class:`ObstacleMover`), so
MuJoCo's collision detection, the contact sensor and the renderer see the obstacle
where the controller's field puts it. Static obstacles stay in the static obstacles body.
Contacts with a mocap body count like any other (the same geoms, the same filter).
In the C loop (:mod:`patrolnav_mj.mujoco.c_step`) the C step puts the bodies at their
poses of the next step (:meth:`ObstacleMover.table`), bit for bit the poses of
:meth:`ObstacleMover.move`.
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import mujoco
import numpy as np

from controllers.geometry.moving_obstacles import MovingEllipse
from controllers.robots.c_moving import motion_table
from controllers.scenario.resolved import ResolvedScenario
from patrolnav_mj.mujoco import names

BODY_SUFFIX = "_body"
"""A moving obstacle's mocap body is its geom's name with this suffix."""


def body_name(obstacle: str) -> str:
    """The mocap body of a moving obstacle."""
    return names.obstacle_geom(obstacle) + BODY_SUFFIX


def obstacle_body(
    spec: mujoco.MjSpec, problem: ResolvedScenario, index: int, static: mujoco.MjsBody
) -> tuple[mujoco.MjsBody, bool]:
    """Where obstacle ``index``'s geoms go: ``(body, moving)``.

    A moving obstacle: a new mocap body at its pose at ``t = 0`` (geoms at its origin);
    else ``static`` (geoms at the obstacle's centre).
    """
    if not problem.moving or not problem.motions[index].moves:
        return static, False
    moving = problem.motions[index]
    body = spec.worldbody.add_body()
    body.name = body_name(moving.name)
    body.mocap = True
    x, y = moving.motion.center_at(0.0)
    body.pos = [x, y, 0.0]
    # the robot-obstacle contact sensor reads the static obstacles body: one more per mocap
    # body, the same settings (robot_contact_sensors adds it to what the loop reads)
    shipped = spec.sensor(names.CONTACT_SENSOR)
    sensor = spec.add_sensor()
    sensor.name = sensor_name(moving.name)
    sensor.type = shipped.type
    sensor.objtype, sensor.objname = shipped.objtype, shipped.objname
    sensor.reftype, sensor.refname = mujoco.mjtObj.mjOBJ_BODY, body.name
    sensor.intprm = list(shipped.intprm)
    return body, True


def sensor_name(obstacle: str) -> str:
    """The contact sensor of a moving obstacle's mocap body."""
    return body_name(obstacle) + "_contacts"


def contact_sensors(model: mujoco.MjModel, problem: ResolvedScenario, shipped: int) -> list[int]:
    """The ``sensordata`` addresses of every robot-obstacle contact sensor (static: one)."""
    addresses = [int(model.sensor_adr[shipped])]
    for moving in problem.motions if problem.moving else ():
        sensor = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_SENSOR, sensor_name(moving.name))
        if sensor >= 0:
            addresses.append(int(model.sensor_adr[sensor]))
    return addresses


class ObstacleMover:
    """Puts every moving obstacle's mocap body at its pose at a time."""

    def __init__(self, model: mujoco.MjModel, motions: Sequence[MovingEllipse]) -> None:
        self.moving: list[tuple[int, MovingEllipse]] = []
        for moving in motions:
            if not moving.moves:
                continue
            body = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_BODY, body_name(moving.name))
            self.moving.append((int(model.body_mocapid[body]), moving))

    def __bool__(self) -> bool:
        return bool(self.moving)

    @property
    def mocap_ids(self) -> list[int]:
        """The mocap index of each moving obstacle (the order of :attr:`moving`)."""
        return [mocap for mocap, _ in self.moving]

    def table(self) -> np.ndarray:
        """The C step's motion table of the moving obstacles (the order of :attr:`moving`).

        :func:`controllers.robots.c_moving.motion_table` (the shield weights are not read
        by the mocap poses: zeros).
        """
        motions = [moving for _, moving in self.moving]
        return motion_table(motions, [0.0] * len(motions))

    def move(self, data: mujoco.MjData, t: float) -> None:
        """Every moving obstacle at its pose at ``t`` (s)."""
        for mocap, moving in self.moving:
            x, y = moving.motion.center_at(t)
            half = 0.5 * moving.motion.turn_at(t)
            data.mocap_pos[mocap] = (x, y, 0.0)
            data.mocap_quat[mocap] = (math.cos(half), 0.0, 0.0, math.sin(half))

    def poses(self, times: np.ndarray) -> np.ndarray:
        """``(T, K, 3)``: ``(x, y, turn)`` of each moving obstacle at each time (for videos)."""
        return np.array(
            [
                [
                    (*m.motion.center_at(float(t)), m.motion.turn_at(float(t)))
                    for _, m in self.moving
                ]
                for t in times
            ]
        ).reshape(len(times), len(self.moving), 3)
