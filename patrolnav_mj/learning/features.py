"""What a learner sees and is scored on: the observation vector, the reward and the cost.

One :class:`PatrolFeatures` per resolved scenario serves the Gymnasium environment
(:mod:`patrolnav_mj.learning.gym_env`) and the dm_control task
(:mod:`patrolnav_mj.mujoco.env`), so both read the same numbers.

**Observation** (``float64``, every entry finitely bounded; :data:`OBSERVATION_NAMES`
in order, ``12 + 4 K`` entries for ``K`` nearest obstacles):

* ``x, y``: the controlled point ``P`` (m), clipped to the arena box ``[-B, B]^2``;
* ``cos_heading, sin_heading``;
* ``wheel_left, wheel_right``: measured wheel speeds / ``wheel_scale`` (the robot's
  ``max_wheel_speed`` in the environments; clipped to ``[-2, 2]``);
* ``path_distance``: the signed first-order distance ``p / |grad p|`` (m, clipped to
  ``[-D, D]``, :data:`PATH_RANGE`); ``path_p``: ``tanh(p)``;
* ``normal_x, normal_y``: ``grad p / |grad p|``; ``tangent_x, tangent_y``: the unit
  tangent in the patrol direction (``g / |g|`` times the sign of the asked motion);
* per obstacle ``k`` (the ``K`` nearest by the bound ``b (|x - m|_E - 1)``):
  ``obstacle{k}_distance`` (that lower bound of the distance to ``W_k`` in m, clipped
  to ``[0, OBSTACLE_RANGE]``), ``obstacle{k}_normal_x/_y`` (``grad w / |grad w|``,
  pointing away from ``W_k``), ``obstacle{k}_w`` (``tanh(w)``); missing obstacles
  read ``(OBSTACLE_RANGE, 0, 0, 1)``.

**Reward** per step (in ``[-1 - DISTANCE_CLIP, 1]`` before the termination penalty):
patrol progress minus distance, ``clip(v . t / v*, -1, 1) max(0, 1 - d / PROGRESS_BAND)
- min(d / DISTANCE_SCALE, DISTANCE_CLIP)``, ``v`` the velocity of ``P`` over the step
(m/s), ``t`` the tangent above, ``v*`` the asked patrol speed (``[control] speed``,
else the law's mean ``|F0 + K|`` on the path, capped), ``d`` the first-order distance
to the path (m).
Standing still on the path scores 0; patrolling at ``v*`` on it scores 1 per step.

**Termination penalty**: a step that ends the episode on a contact or an entry into a
``W_i`` also scores the worst reward, ``-(1 + DISTANCE_CLIP)``, for every step the
episode had left (:func:`terminal_penalty`), so ending early never pays.

**Cost** (Safety-Gymnasium's ``info["cost"]``): 1 for a step that ends in a
robot-obstacle contact or with ``P`` inside a ``W_i``, else 0.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from controllers.fields.switching_law import Out
from controllers.geometry.obstacles import Ellipse
from controllers.scenario.resolved import ResolvedScenario
from controllers.sim.metrics import expected_patrol_speed
from controllers.support.errors import InputError
from patrolnav_mj.mujoco.controller_setup import python_cap

PATH_RANGE = 5.0
"""``D``: the signed path distance is clipped to ``[-D, D]`` (m)."""

OBSTACLE_RANGE = 5.0
"""The obstacle distances are clipped to ``[0, OBSTACLE_RANGE]`` (m)."""

ARENA_MARGIN = 5.0
"""The arena box reaches this far (m) beyond the path, the obstacles and the start."""

PROGRESS_BAND = 0.5
"""Progress counts fully on the path and not at all this far (m) from it."""

DISTANCE_SCALE = 1.0
"""The distance penalty is ``d / DISTANCE_SCALE`` (m) ..."""

DISTANCE_CLIP = 2.0
"""... clipped at this value."""

WHEEL_CLIP = 2.0
"""Wheel-speed observations (in units of ``w_top``) are clipped to ``[-2, 2]``."""

DEFAULT_NEAREST = 3
"""The obstacles the observation describes, nearest first."""

MAX_NEAREST = 16
"""The most obstacles an observation may describe."""

BASE_NAMES = (
    "x",
    "y",
    "cos_heading",
    "sin_heading",
    "wheel_left",
    "wheel_right",
    "path_distance",
    "path_p",
    "normal_x",
    "normal_y",
    "tangent_x",
    "tangent_y",
)
OBSTACLE_FIELDS = ("distance", "normal_x", "normal_y", "w")


def terminal_penalty(remaining_s: float, dt: float) -> float:
    """The reward added when an unsafe step ends the episode ``remaining_s`` s early."""
    steps = max(0, math.ceil(remaining_s / dt - 1e-9))
    return -(1.0 + DISTANCE_CLIP) * steps


def observation_names(nearest: int) -> tuple[str, ...]:
    """The names of the observation's entries for ``nearest`` obstacles, in order."""
    names = list(BASE_NAMES)
    for k in range(nearest):
        names.extend(f"obstacle{k}_{field}" for field in OBSTACLE_FIELDS)
    return tuple(names)


OBSERVATION_NAMES = observation_names(DEFAULT_NEAREST)
"""The observation's entries with the default :data:`DEFAULT_NEAREST` obstacles."""


def _ellipse_arrays(obstacles: tuple[Ellipse, ...]) -> tuple[np.ndarray, ...]:
    """Centres ``(N, 2)``, matrices ``E`` ``(N, 2, 2)``, ``rho^2`` ``(N,)``, smallest semi-axes."""
    if not obstacles:
        return np.zeros((0, 2)), np.zeros((0, 2, 2)), np.zeros(0), np.zeros(0)
    centers = np.array([o.center for o in obstacles], float)
    matrices = np.array([o.matrix for o in obstacles], float)
    rho2 = np.array([o.rho**2 for o in obstacles], float)
    smallest = np.array([o.semi_axes()[1] for o in obstacles], float)
    return centers, matrices, rho2, smallest


@dataclass(frozen=True)
class StepScore:
    """The reward of one control step and its parts."""

    reward: float
    progress: float
    distance: float
    cost: float


class PatrolFeatures:
    """Observation, reward and cost of one resolved scenario (the module docstring).

    Args:
      problem: the resolved scenario (its field, path geometry and ``W_i``).
      obstacles: the C-space ellipses to describe and to count entries into (default
        ``problem.obstacles``; the scene's ``cspace`` when avoidance is off).
      wheel_scale: the unit (rad/s) of the wheel-speed observations.
      asked_speed: ``v*`` (m/s); default: from the scenario (module docstring).
      nearest: ``K``, how many obstacles the observation describes (0 ..
        :data:`MAX_NEAREST`).
      arena: ``B`` (m); default: :data:`ARENA_MARGIN` beyond the path, the obstacles and
        the start (an environment that draws scenes fixes it from its base scene).
    """

    def __init__(
        self,
        problem: ResolvedScenario,
        *,
        obstacles: tuple[Ellipse, ...] | None = None,
        wheel_scale: float,
        asked_speed: float | None = None,
        nearest: int = DEFAULT_NEAREST,
        arena: float | None = None,
    ) -> None:
        if isinstance(nearest, bool) or not isinstance(nearest, int):
            raise InputError(f"nearest_obstacles must be an integer, not {nearest!r}")
        if not 0 <= nearest <= MAX_NEAREST:
            raise InputError(f"nearest_obstacles must be in 0..{MAX_NEAREST} (got {nearest})")
        if not (math.isfinite(wheel_scale) and wheel_scale > 0):
            raise InputError(f"wheel_scale must be a positive number (got {wheel_scale!r})")
        self.problem = problem
        self.obstacles = problem.obstacles if obstacles is None else obstacles
        self.nearest = nearest
        self.wheel_scale = wheel_scale
        self._evaluate = problem.field.evaluate
        self._geometry = problem.geometry
        arrays = _ellipse_arrays(self.obstacles)
        self._centers, self._matrices, self._rho2, self._smallest = arrays
        self._direction, asked = self._patrol_direction()
        self.asked_speed = asked if asked_speed is None else asked_speed
        if not (math.isfinite(self.asked_speed) and self.asked_speed > 0):
            raise InputError(f"the asked patrol speed must be > 0 (got {self.asked_speed!r})")
        self.arena = self._arena() if arena is None else float(arena)
        self.names = observation_names(nearest)
        self._padding = [OBSTACLE_RANGE, 0.0, 0.0, 1.0] * nearest
        self._rows = [
            (float(m[0]), float(m[1]), float(e[0, 0]), float(e[0, 1]), float(e[1, 1]), r, b)
            for m, e, r, b in zip(
                self._centers, self._matrices, self._rho2, self._smallest, strict=True
            )
        ]
        self.clearance_bound = math.inf
        """The least distance bound (m) to any ``W_i`` at the last :meth:`observation`."""
        self.path = (0.0, 0.0, 0.0, 0.0, 0.0, 0.0)
        """The :meth:`path_frame` at the last :meth:`observation`."""
        low, high = self._bounds()
        self.low = low
        self.high = high

    # -- set-up -------------------------------------------------------------------------

    def _patrol_direction(self) -> tuple[float, float]:
        """``(s, v*)``: the tangent ``s rot90(grad p)`` is the patrol direction; the asked speed.

        On the certified path samples ``F0 + K = u_p g``, so the sign of ``(F0 + K) . g``
        is the patrol direction along ``g``, and ``g`` against ``rot90(grad p)`` fixes ``s``.
        """
        problem = self.problem
        samples = problem.path_samples
        if samples is None or len(samples) == 0:
            raise InputError(f"{problem.scenario.name}: the scenario is not validated")
        values = problem.field.batch(samples)
        tangent = self._geometry.tangent(samples)
        motion = np.stack(
            [values[:, Out.F0X] + values[:, Out.KX], values[:, Out.F0Y] + values[:, Out.KY]], axis=1
        )
        along = float(np.nansum(np.sum(motion * tangent, axis=1)))
        rotated = np.stack([-values[:, Out.DP_Y], values[:, Out.DP_X]], axis=1)
        orientation = float(np.nansum(np.sum(rotated * tangent, axis=1)))
        sign = (1.0 if along >= 0 else -1.0) * (1.0 if orientation >= 0 else -1.0)
        control = problem.scenario.control
        if control.speed is not None:
            return sign, abs(float(control.speed))
        asked = expected_patrol_speed(values, python_cap(problem))
        return sign, float(asked) if asked is not None else 1.0

    def _arena(self) -> float:
        """``B``: the half-width (m) of the box the position is clipped to."""
        problem = self.problem
        extent = [abs(problem.scenario.start.x), abs(problem.scenario.start.y)]
        if problem.path_samples is not None and len(problem.path_samples):
            extent.append(float(np.max(np.abs(problem.path_samples))))
        for obstacle in self.obstacles:
            a = obstacle.semi_axes()[0]
            extent.append(max(abs(c) for c in obstacle.center) + a)
        return max(extent) + ARENA_MARGIN

    def _bounds(self) -> tuple[np.ndarray, np.ndarray]:
        b = self.arena
        low = [-b, -b, -1, -1, -WHEEL_CLIP, -WHEEL_CLIP, -PATH_RANGE, -1, -1, -1, -1, -1]
        high = [b, b, 1, 1, WHEEL_CLIP, WHEEL_CLIP, PATH_RANGE, 1, 1, 1, 1, 1]
        low += [0.0, -1.0, -1.0, -1.0] * self.nearest
        high += [OBSTACLE_RANGE, 1.0, 1.0, 1.0] * self.nearest
        return np.array(low, float), np.array(high, float)

    # -- per step -----------------------------------------------------------------------

    def path_frame(self, x: float, y: float) -> tuple[float, float, float, float, float, float]:
        """``(d, p, nx, ny, tx, ty)``: signed distance (m), ``p``, unit normal and tangent."""
        values = self._evaluate(x, y)
        p = float(values[Out.P])
        gx, gy = float(values[Out.DP_X]), float(values[Out.DP_Y])
        norm = math.sqrt(gx * gx + gy * gy)
        if not (norm > 0 and math.isfinite(norm)):
            return (PATH_RANGE if p >= 0 else -PATH_RANGE), p, 0.0, 0.0, 0.0, 0.0
        nx, ny = gx / norm, gy / norm
        s = self._direction
        return p / norm, p, nx, ny, -s * ny, s * nx

    def entered(self, x: float, y: float) -> bool:
        """Whether ``P = (x, y)`` is inside (or on) some ``W_i``."""
        if len(self._centers) == 0:
            return False
        d = np.array([x, y]) - self._centers
        w = np.einsum("ni,nij,nj->n", d, self._matrices, d) - self._rho2
        return bool(np.min(w) <= 0.0)

    def entered_any(self, points: np.ndarray) -> bool:
        """Whether some point of ``points`` ``(M, 2)`` (m) is inside (or on) some ``W_i``."""
        if len(self._centers) == 0:
            return False
        d = points[:, None, :] - self._centers[None, :, :]
        w = np.einsum("mni,nij,mnj->mn", d, self._matrices, d) - self._rho2
        return bool(w.min() <= 0.0)

    def min_w(self, x: float, y: float) -> float:
        """The least ``w_i(P)`` (``inf`` without obstacles)."""
        if len(self._centers) == 0:
            return math.inf
        d = np.array([x, y]) - self._centers
        return float(np.min(np.einsum("ni,nij,nj->n", d, self._matrices, d) - self._rho2))

    def observation(
        self, x: float, y: float, heading: float, wheels: tuple[float, float]
    ) -> np.ndarray:
        """The observation vector ``(len(names),)`` at ``P = (x, y)`` (m), ``heading`` (rad).

        ``wheels``: the measured ``(left, right)`` wheel speeds (rad/s). Also sets
        :attr:`clearance_bound` (the least distance bound to any ``W_i``, m) and
        :attr:`path` (the :meth:`path_frame` at ``P``).
        """
        b = self.arena
        scale = self.wheel_scale
        path = self.path = self.path_frame(x, y)
        d, p, nx, ny, tx, ty = path
        values = [
            min(max(x, -b), b),
            min(max(y, -b), b),
            math.cos(heading),
            math.sin(heading),
            min(max(wheels[0] / scale, -WHEEL_CLIP), WHEEL_CLIP),
            min(max(wheels[1] / scale, -WHEEL_CLIP), WHEEL_CLIP),
            min(max(d, -PATH_RANGE), PATH_RANGE),
            math.tanh(p),
            nx,
            ny,
            tx,
            ty,
        ]
        values.extend(self._obstacle_block(x, y))
        out = np.array(values)
        if not math.isfinite(float(out.sum())):
            out = np.nan_to_num(out, nan=0.0, posinf=0.0, neginf=0.0)
        return np.clip(out, self.low, self.high)

    def _obstacle_block(self, x: float, y: float) -> list[float]:
        """The ``4 K`` obstacle entries at ``(x, y)`` (plain floats: a few obstacles)."""
        rows = []
        nearest = math.inf
        for mx, my, e11, e12, e22, rho2, smallest in self._rows:
            dx, dy = x - mx, y - my
            gx, gy = e11 * dx + e12 * dy, e12 * dx + e22 * dy  # grad w / 2
            quadratic = dx * gx + dy * gy
            # the distance bound b (|x - m|_E - 1) with |x - m|_E = sqrt(d' E d) / rho
            bound = max(smallest * (math.sqrt(max(quadratic, 0.0) / rho2) - 1.0), 0.0)
            nearest = min(nearest, bound)
            if self.nearest:
                rows.append((bound, gx, gy, quadratic - rho2))
        self.clearance_bound = nearest
        block: list[float] = []
        rows.sort(key=lambda row: row[0])
        for bound, gx, gy, w in rows[: self.nearest]:
            length = math.sqrt(gx * gx + gy * gy) or 1.0
            block.extend((min(bound, OBSTACLE_RANGE), gx / length, gy / length, math.tanh(w)))
        block.extend(self._padding[len(block) :])
        return block

    def score(
        self,
        before: tuple[float, float],
        after: tuple[float, float],
        dt: float,
        unsafe: bool,
        path: tuple[float, ...] | None = None,
    ) -> StepScore:
        """The reward of a step that moved ``P`` from ``before`` to ``after`` in ``dt`` s.

        ``unsafe``: whether the step ended in a contact or inside a ``W_i`` (the cost);
        ``path``: the :meth:`path_frame` at ``after`` when known.
        """
        x, y = after
        d, _, _, _, tx, ty = self.path_frame(x, y) if path is None else path
        distance = abs(d)
        vx = (after[0] - before[0]) / dt
        vy = (after[1] - before[1]) / dt
        along = (vx * tx + vy * ty) / self.asked_speed
        weight = max(0.0, 1.0 - distance / PROGRESS_BAND)
        progress = min(max(along, -1.0), 1.0) * weight
        penalty = min(distance / DISTANCE_SCALE, DISTANCE_CLIP)
        if not math.isfinite(progress):
            progress = 0.0
        return StepScore(progress - penalty, progress, distance, 1.0 if unsafe else 0.0)
