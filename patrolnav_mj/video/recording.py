"""A recorded rollout as the renderer needs it: the states, the scene's sketch, the words.

:class:`RecordedRun` (picklable, for worker processes) holds what
:class:`patrolnav_mj.video.frames.FrameRenderer` draws: the logged states, a
:class:`SceneSketch` of the path and the obstacles, the narration, and the steps
where the robot touches an obstacle or is inside a ``W_i``
(:func:`step_flags`); :func:`frame_steps` says which logged step each frame shows.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass
from typing import Any

import numpy as np

from controllers.geometry.moving_obstacles import MovingEllipse
from controllers.scenario.resolved import ResolvedScenario
from controllers.sim.moving_metrics import moving_w_values
from patrolnav_mj.mujoco import names
from patrolnav_mj.video.narration import Narration, narrate
from patrolnav_mj.video.occlusion import Prisms

DASH_SPACING_M = 0.08
"""One close-range dash every this much along the path (m), as the scene's markers."""


def frame_steps(t: np.ndarray, fps: int) -> np.ndarray:
    """Indices ``(N,)`` of the logged steps shown by each frame: frame ``k`` at ``k / fps`` s."""
    duration = float(t[-1] - t[0])
    count = max(1, round(duration * fps))
    times = t[0] + np.arange(count) / fps
    return np.clip(np.searchsorted(t, times - 1e-9), 0, len(t) - 1)


@dataclass(frozen=True)
class SceneSketch:
    """What the overlays and the framing need to know about the scene (metres).

    Attributes:
      path: samples of the path ``(M, 2)``.
      cspace: the C-space ellipses' outlines, one ``(64, 2)`` each.
      physical: the physical obstacles' outlines, one ``(64, 2)`` each.
      names: the obstacles' names.
      centres: their centres ``(n, 2)``.
      footprint_radius: the robot's footprint radius ``R``.
      prisms: the physical obstacles as elliptic prisms (what hides the trail).
      dashes: the close-range dashes' centres on the path ``(D, 2)`` (m).
      dash_tangents: the path's unit tangent there ``(D, 2)``.
    """

    path: np.ndarray
    cspace: tuple[np.ndarray, ...]
    physical: tuple[np.ndarray, ...]
    names: tuple[str, ...]
    centres: np.ndarray
    footprint_radius: float
    prisms: Prisms
    dashes: np.ndarray = dataclasses.field(default_factory=lambda: np.empty((0, 2)))
    dash_tangents: np.ndarray = dataclasses.field(default_factory=lambda: np.empty((0, 2)))


def spaced(points: np.ndarray, spacing: float) -> np.ndarray:
    """Indices of ``points`` ``(M, 2)``, greedily kept at least ``spacing`` apart (m)."""
    kept: list[int] = []
    chosen = np.empty((0, 2))
    for index, point in enumerate(points):
        if len(chosen) == 0 or np.min(np.hypot(*(chosen - point).T)) >= spacing:
            kept.append(index)
            chosen = np.vstack([chosen, point])
    return np.array(kept, dtype=np.int64)


def step_flags(result: Any, problem: ResolvedScenario) -> tuple[np.ndarray, np.ndarray]:
    """Per logged step ``(K,)``: the obstacle the robot touches and the ``W_i`` it is in (-1).

    Contacts are the rollout's (time, robot geom, obstacle geom, distance) at every step
    (``obstacle_<name>`` geoms); "inside" is ``w_i < 0`` at the controlled point.
    """
    t = result.t
    obstacles = problem.obstacles
    touching = np.full(len(t), -1, dtype=np.int64)
    inside = np.full(len(t), -1, dtype=np.int64)
    if not obstacles or len(t) == 0:
        return touching, inside
    index = {names.obstacle_geom(w.name): i for i, w in enumerate(obstacles)}
    dt = float(t[1] - t[0]) if len(t) > 1 else 1.0
    for time_s, _, obstacle_geom, _ in result.contacts:
        if obstacle_geom in index:
            touching[min(len(t) - 1, round((time_s - float(t[0])) / dt))] = index[obstacle_geom]
    values = _w_values(problem, t, result.positions)
    smallest = np.argmin(values, axis=1)
    entered = values[np.arange(len(t)), smallest] < 0
    inside[entered] = smallest[entered]
    return touching, inside


@dataclass(frozen=True)
class RecordedRun:
    """A rollout as the renderer needs it (picklable, for worker processes).

    Attributes:
      title: the caption's first words (the scenario name).
      model: the simulated ``MjModel``.
      t: logged times ``(K,)`` (s); qpos: states ``(K, nq)``; positions: the
        controlled point ``(K, 2)`` (m); sigma: the branch in force ``(K,)``.
      sketch: the scene for the overlays and the framing.
      narration: what the controller does at each step, in words.
      base_qpos: where the robot's free joint starts in ``qpos``.
      alert: ``(K,)`` the steps where the robot touches an obstacle or the controlled
        point is inside a ``W_i`` (the trail's red stretches).
    """

    title: str
    model: Any
    t: np.ndarray
    qpos: np.ndarray
    positions: np.ndarray
    sigma: np.ndarray
    sketch: SceneSketch
    narration: Narration
    base_qpos: int
    alert: np.ndarray = dataclasses.field(default_factory=lambda: np.zeros(0, dtype=bool))
    motions: tuple[MovingEllipse, ...] = ()
    """Moving obstacles: every ``W_i``'s motion (the frames move their mocap bodies)."""

    @classmethod
    def of(cls, problem: ResolvedScenario, result: Any) -> RecordedRun:
        """From a ``RolloutResult`` (:mod:`patrolnav_mj.mujoco.rollout`) with ``record_states``."""
        from patrolnav_mj.scenarios.validation import path_samples

        if result.qpos is None:
            raise ValueError("rendering needs a rollout with record_states=True")
        from patrolnav_mj.mujoco.scene import OBSTACLE_HEIGHT

        obstacles = problem.obstacles
        samples = path_samples(problem)
        physical = result.scene.physical
        prisms = Prisms(
            np.array([e.center for e in physical], dtype=float).reshape(-1, 2),
            np.array([e.matrix for e in physical], dtype=float).reshape(-1, 2, 2),
            np.array([e.rho for e in physical], dtype=float),
            OBSTACLE_HEIGHT,
        )
        path = np.asarray(samples, dtype=float).reshape(-1, 2)
        dashes = path[spaced(path, DASH_SPACING_M)] if len(path) else path
        sketch = SceneSketch(
            path=path,
            cspace=tuple(w.boundary(64) for w in obstacles),
            physical=tuple(shape.boundary(64) for shape in result.scene.physical),
            # a moving obstacle's label would stay where it started: left out (its 3D body moves)
            names=tuple("" if moving.moves else moving.name for moving in problem.motions)
            if problem.moving
            else tuple(w.name for w in obstacles),
            centres=np.array([w.center for w in obstacles], dtype=float).reshape(-1, 2),
            footprint_radius=float(problem.scenario.robot.footprint_radius),
            prisms=prisms,
            dashes=dashes,
            dash_tangents=problem.geometry.tangent(dashes) if len(dashes) else dashes,
        )
        positions = result.positions
        if obstacles:
            barrier = 1.0 / np.maximum(_w_values(problem, result.t, positions), 1e-12)
        else:
            barrier = np.zeros((len(positions), 0))
        metrics = result.metrics
        reached = metrics.time_to_path_s if metrics.reached_path else None
        touching, inside = step_flags(result, problem)
        narration = narrate(
            problem.field.batch(positions),
            result.t,
            positions,
            result.sigma,
            sketch.centres,
            sketch.names,
            barrier,
            reached,
            samples.mean(axis=0) if len(samples) else np.zeros(2),
            touching=touching,
            inside=inside,
        )
        return cls(
            problem.scenario.name,
            result.scene.model,
            result.t,
            result.qpos,
            positions,
            result.sigma,
            sketch,
            narration,
            int(result.scene.free_qpos),
            (touching >= 0) | (inside >= 0),
            problem.motions,
        )


def _w_values(problem: ResolvedScenario, t: np.ndarray, positions: np.ndarray) -> np.ndarray:
    """``(K, n)``: every ``w_i`` at the logged positions (at their times, when obstacles move)."""
    if problem.moving:
        return moving_w_values(problem.motions, t, positions).T
    return np.column_stack([w.w(positions) for w in problem.obstacles])
