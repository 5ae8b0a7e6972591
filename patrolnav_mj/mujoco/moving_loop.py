"""What a rollout's loop does for moving obstacles: the Python loop's clock, the C loop's binding.

* :func:`obstacle_clock` (the step-by-step loop): before step ``k`` the mocap bodies go to
  their poses at ``t = k dt`` (:class:`~patrolnav_mj.mujoco.moving_scene.ObstacleMover`)
  and a Python controller with time-varying barriers gets ``time = t``;
* :func:`move_in_c` (the C loop, :mod:`patrolnav_mj.mujoco.c_step`): the C step counts the
  mocap bodies' contact sensors and puts the bodies at each next step's poses itself;
  the compiled moving controller keeps its own clock (control step ``k``: ``t = k dt``).

Both place the bodies bit for bit alike (``tests/test_moving_c_twin.py``). Units: s.
"""

from __future__ import annotations

from collections.abc import Callable

import mujoco

from controllers.fields.moving_baselines import MovingGuidingVectorField
from controllers.robots.c_controller import NativeController
from controllers.robots.c_moving import MovingNativeController
from controllers.robots.law_controller import LawController
from controllers.robots.moving_controller import MovingPatrolController
from controllers.scenario.resolved import ResolvedScenario
from patrolnav_mj.mujoco.c_step import BoundStep
from patrolnav_mj.mujoco.moving_scene import ObstacleMover, contact_sensors
from patrolnav_mj.mujoco.scene import SceneModel


def obstacle_clock(
    problem: ResolvedScenario, model: mujoco.MjModel, controller: object
) -> Callable[[mujoco.MjData, float], None] | None:
    """What moves the obstacles and sets the controller's clock before a step (``None``: static)."""
    if not problem.moving:
        return None
    mover = ObstacleMover(model, problem.motions)
    timed: MovingPatrolController | MovingGuidingVectorField | None = None
    if isinstance(controller, MovingPatrolController):
        timed = controller
    elif isinstance(controller, LawController) and isinstance(
        controller.law, MovingGuidingVectorField
    ):
        timed = controller.law  # gvf-cbf with its time-varying barriers

    def move(data: mujoco.MjData, t: float) -> None:
        mover.move(data, t)
        if timed is not None:
            timed.time = t

    return move


def move_in_c(
    step: BoundStep,
    compiled: NativeController,
    problem: ResolvedScenario,
    scene: SceneModel,
    data: mujoco.MjData,
) -> None:
    """Moving obstacles in the C step: their contact sensors, their mocap poses each step.

    ``data`` holds the initial state: the bodies are put at their ``t = 0`` poses here.
    """
    if not isinstance(compiled, MovingNativeController):
        raise RuntimeError("a moving scene's C loop needs the moving controller")
    model = scene.model
    mover = ObstacleMover(model, problem.motions)
    mover.move(data, 0.0)  # the first step's poses (the C step puts each next one)
    step.bind_moving(
        contact_sensors(model, problem, scene.contact_sensor)[1:],
        compiled.place_address,
        mover.table(),
        mover.mocap_ids,
        data,
    )
