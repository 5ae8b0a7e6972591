"""A finished MuJoCo rollout: its result record, and how a stepped run becomes one.

:class:`RolloutResult` holds the logged run and its metrics; :func:`finished_rollout`
builds it from what a stepping loop of :mod:`patrolnav_mj.mujoco.rollout` established
(:class:`RunEnd`), :func:`invalid_start_result` for a start that is not simulated.
Used by :func:`patrolnav_mj.mujoco.rollout.rollout` (which re-exports these names).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import mujoco
import numpy as np

from controllers.geometry.obstacles import min_w
from controllers.robots.c_layout import LOG_HEADING, LOG_POSE, LOG_POSITION, LOG_SIGMA, LOG_WHEELS
from controllers.scenario.resolved import ResolvedScenario
from controllers.sim.metrics import Metrics, failed_run_metrics
from controllers.sim.outcome import Outcome, outcome
from patrolnav_mj.mujoco.contacts import clearance as clearance_of
from patrolnav_mj.mujoco.rollout_metrics import rollout_metrics
from patrolnav_mj.mujoco.run_checks import instability
from patrolnav_mj.mujoco.scene import SceneModel


@dataclass
class RolloutResult:
    """A finished MuJoCo rollout.

    Attributes:
      t: times ``(K,)`` (s) of the logged steps, from 0.
      positions: controlled point ``(K, 2)`` (m).
      headings: ``(K,)`` (rad).
      sigma: switching sign in force at each step ``(K,)`` (|sigma| < 1: sliding).
      wheel_commands: ``(K, 2)`` commanded ``(left, right)`` wheel speeds (rad/s).
      contacts: ``(t, robot geom, obstacle geom, dist)`` of every robot-obstacle contact.
      metrics: the metrics record.
      scene: the model that was simulated.
      qpos: ``(K, nq)`` when ``record_states`` was set, else ``None``.
    """

    t: np.ndarray
    positions: np.ndarray
    headings: np.ndarray
    sigma: np.ndarray
    wheel_commands: np.ndarray
    contacts: list[tuple[float, str, str, float]]
    metrics: Metrics
    scene: SceneModel
    qpos: np.ndarray | None = None
    qvel: np.ndarray | None = field(default=None, repr=False)
    native: bool = False
    problem: ResolvedScenario | None = field(default=None, repr=False)

    @property
    def pose(self) -> np.ndarray:
        """``(K, 3)``: the axle centre ``(x, y)`` (m) and the heading (rad).

        The axle centre is ``offset`` behind the controlled point along the heading.
        """
        offset = self.problem.scenario.robot.offset if self.problem is not None else 0.0
        return np.column_stack(
            [
                self.positions[:, 0] - offset * np.cos(self.headings),
                self.positions[:, 1] - offset * np.sin(self.headings),
                self.headings,
            ]
        )

    @property
    def min_w(self) -> np.ndarray:
        """``(K,)``: ``min_i w_i`` at the controlled point (``+inf`` without obstacles)."""
        obstacles = self.problem.obstacles if self.problem is not None else ()
        return min_w(obstacles, self.positions)

    @property
    def outcome(self) -> Outcome:
        """The verdict and exit status of the run (:func:`controllers.sim.outcome.outcome`)."""
        return outcome(self.metrics)


@dataclass(frozen=True)
class RunEnd:
    """What the stepping loop established, for :func:`finished_rollout`.

    Contacts ``(t, geom, geom, dist)``, the contact steps, the smallest clearance so far
    (m, ``inf`` if none), the status and its message.
    """

    contacts: list[tuple[float, str, str, float]]
    contact_steps: int
    clearance: float
    status: str
    message: str


def finished_rollout(
    problem: ResolvedScenario,
    scene: SceneModel,
    data: mujoco.MjData,
    log: np.ndarray,
    done: int,
    end: RunEnd,
    *,
    qpos_log: np.ndarray | None = None,
    qvel_log: np.ndarray | None = None,
    native: bool,
) -> RolloutResult:
    """The :class:`RolloutResult` of a stepped run (shared by :func:`rollout` and the sweeps').

    Logs the state after the last of the ``done`` steps (kinematics without the
    callback), checks it for instability, takes the final clearance and builds the
    metrics. ``log`` is ``(steps + 1, len(LOG_COLUMNS))``; rows ``0..done`` are kept.
    """
    model = scene.model
    site = data.site_xpos[scene.control_site]
    xmat = data.xmat[scene.base_body]
    dt = model.opt.timestep
    status, message, clearance = end.status, end.message, end.clearance
    mujoco.mj_kinematics(model, data)
    log[done, LOG_POSE] = site[0], site[1], math.atan2(xmat[3], xmat[0])
    log[done, LOG_POSE.stop :] = log[done - 1, LOG_POSE.stop :]
    if qpos_log is not None and qvel_log is not None:
        qpos_log[done] = data.qpos
        qvel_log[done] = data.qvel
    problem_text = instability(model, data)
    if status == "ok" and problem_text:
        status, message = "unstable", f"t = {done * dt:.3f} s: {problem_text}"
    if scene.obstacle_geoms:
        clearance = min(clearance, clearance_of(model, data, scene))
    count = done + 1
    log = log[:count]
    t = np.arange(count) * dt
    metrics = rollout_metrics(
        problem,
        t,
        log[:, LOG_POSITION],
        log[:, LOG_HEADING],
        log[:, LOG_SIGMA],
        end.contacts,
        end.contact_steps,
        clearance if math.isfinite(clearance) else None,
        status,
        message,
    )
    return RolloutResult(
        t=t,
        positions=log[:, LOG_POSITION].copy(),
        headings=log[:, LOG_HEADING].copy(),
        sigma=log[:, LOG_SIGMA].copy(),
        wheel_commands=log[:, LOG_WHEELS].copy(),
        contacts=end.contacts,
        metrics=metrics,
        scene=scene,
        qpos=None if qpos_log is None else qpos_log[:count],
        qvel=None if qvel_log is None else qvel_log[:count],
        native=native,
        problem=problem,
    )


def invalid_start_result(
    problem: ResolvedScenario, scene: SceneModel, reason: str
) -> RolloutResult:
    """The result of a run not simulated: the start pose only, ``status = "invalid_start"``."""
    x, y = problem.start_point
    theta = problem.start_heading
    metrics = failed_run_metrics(
        problem, "invalid_start", reason, mode="mujoco", model="differential-drive"
    )
    return RolloutResult(
        t=np.zeros(1),
        positions=np.array([[x, y]]),
        headings=np.array([theta]),
        sigma=np.ones(1),
        wheel_commands=np.zeros((1, 2)),
        contacts=[],
        metrics=metrics,
        scene=scene,
        problem=problem,
    )
