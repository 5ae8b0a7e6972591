"""The scenes of a learning environment: one per reset, drawn from a seeded generator.

A :class:`SceneSource` holds the base scenario and, optionally, a *sampler*: a
sweep's plan (:func:`patrolnav_mj.sweeps.expand.expand` of a spec, duck-typed as
:class:`SceneSampler`), whose run ``i`` is a draw of the spec's distributions (the
start, the gains, generated obstacles). :meth:`SceneSource.draw` picks ``i`` with the
environment's generator, so ``reset(seed=s)`` is the same scene for the same ``s``.
Without a sampler the start is the base start moved by a uniform draw in a disc of
``start_noise`` metres and turned by a uniform heading (``start_noise = 0``: the base
scene exactly, the paper's). Draws whose start is refused (inside or too near a
``W_i``, next to the singular set) are drawn again, at most :data:`MAX_DRAWS` times.

Compiled scenes are kept per obstacle set, robot and gains (:data:`CACHE_SIZE`), so
a new start on a known scene costs no validation and no compile.
"""

from __future__ import annotations

import dataclasses
import math
from collections import OrderedDict
from dataclasses import dataclass
from typing import Any, Protocol

import numpy as np

from controllers.scenario.config import Scenario, StartConfig
from controllers.scenario.resolved import ResolvedScenario, start_problems
from controllers.support.errors import InputError
from patrolnav_mj.mujoco.controller_setup import control_decimation
from patrolnav_mj.mujoco.scene import SceneModel, build_scene
from patrolnav_mj.scenarios.validation import validated_problem

MAX_DRAWS = 100
"""Draws :meth:`SceneSource.draw` makes before it gives up (one-line error)."""

CACHE_SIZE = 8
"""Compiled scenes kept per source."""


class SceneRun(Protocol):
    """A sweep run: the scenario it made (``None`` when it could not), and why not."""

    @property
    def scenario(self) -> Scenario | None:
        """The drawn scenario."""
        ...

    @property
    def error(self) -> str:
        """Why no scenario was made (empty when one was)."""
        ...


class SceneSampler(Protocol):
    """What a sweep's plan offers: ``total`` runs, run ``i`` deterministic in ``i``."""

    @property
    def total(self) -> int:
        """How many runs there are."""
        ...

    def run(self, index: int) -> Any:
        """Run ``index`` (a :class:`SceneRun`)."""
        ...


@dataclass(frozen=True)
class Scene:
    """One compiled scene: the scenario as run, its scene model and control period.

    Attributes:
      problem: the validated scenario with the drawn start.
      scene: the compiled MuJoCo scene (visual geoms when built for rendering).
      frame_skip: physics steps per control step.
      key: what the compile depends on (the cache key).
    """

    problem: ResolvedScenario
    scene: SceneModel
    frame_skip: int
    key: tuple[Any, ...]


def _scene_key(scenario: Scenario) -> tuple[Any, ...]:
    """What the compiled scene and the field depend on (everything but the start)."""
    return (
        scenario.path,
        scenario.obstacles,
        scenario.control,
        scenario.robot,
        scenario.duration_s,
    )


class SceneSource:
    """Base scenario, sampler, overrides; draws and compiles the scenes (module docstring).

    Args:
      scenario: the base scenario.
      sampler: a sweep plan, or ``None``.
      start_noise: without a sampler: the radius (m) of the uniform start disc.
      control_rate_hz: the control rate (Hz) written into every scenario (the shield's and
        the law's period); ``None``: the scenario's own (every physics step when unset).
      duration: the episode's simulated time (s); ``None``: the scenario's.
      visuals: compile the visual-only geoms (for rendering).
    """

    def __init__(
        self,
        scenario: Scenario,
        *,
        sampler: SceneSampler | None = None,
        start_noise: float = 0.5,
        control_rate_hz: float | None = 50.0,
        duration: float | None = None,
        visuals: bool = False,
    ) -> None:
        if not (isinstance(start_noise, int | float) and not isinstance(start_noise, bool)):
            raise InputError(f"start_noise must be a number of metres, not {start_noise!r}")
        if not (math.isfinite(start_noise) and start_noise >= 0):
            raise InputError(f"start_noise must be >= 0 m (got {start_noise})")
        if sampler is not None and sampler.total <= 0:
            raise InputError("randomize: the sweep has no runs")
        self.base = self._overridden(scenario, control_rate_hz, duration)
        self.sampler = sampler
        self.start_noise = float(start_noise)
        self.control_rate_hz = control_rate_hz
        self.duration = duration
        self.visuals = visuals
        self._cache: OrderedDict[tuple[Any, ...], Scene] = OrderedDict()
        self.base_scene = self.compiled(self.base)

    @staticmethod
    def _overridden(
        scenario: Scenario, control_rate_hz: float | None, duration: float | None
    ) -> Scenario:
        control = scenario.control
        if control_rate_hz is not None:
            control = dataclasses.replace(control, control_rate_hz=float(control_rate_hz))
        top: dict[str, Any] = {}
        if duration is not None:
            top["duration_s"] = float(duration)
        return dataclasses.replace(scenario, control=control, **top)

    def compiled(self, scenario: Scenario) -> Scene:
        """The scene of ``scenario`` (validated, compiled; from the cache when known).

        Raises:
          InputError: the scenario fails validation (one line).
        """
        key = _scene_key(scenario)
        known = self._cache.get(key)
        if known is not None:
            self._cache.move_to_end(key)
            problem = self.with_start(known.problem, scenario.start)
            return dataclasses.replace(known, problem=problem)
        problem = validated_problem(scenario)
        scene = build_scene(problem, visuals=self.visuals)
        compiled = Scene(problem, scene, control_decimation(problem, scene.model), key)
        self._cache[key] = compiled
        if len(self._cache) > CACHE_SIZE:
            self._cache.popitem(last=False)
        return compiled

    @staticmethod
    def with_start(problem: ResolvedScenario, start: StartConfig) -> ResolvedScenario:
        """``problem`` with another start, its start checks redone (the rest is kept).

        Raises:
          InputError: the start is refused (the first reason).
        """
        if problem.scenario.start == start:
            return problem
        scenario = dataclasses.replace(problem.scenario, start=start)
        moved = dataclasses.replace(problem, scenario=scenario, start_problems=())
        reasons = start_problems(moved)
        if reasons:
            raise InputError(f"{scenario.name}: start: {reasons[0]}")
        return dataclasses.replace(moved, start_problems=tuple(reasons))

    def draw(self, rng: np.random.Generator) -> Scene:
        """A scene drawn with ``rng`` (see the module docstring).

        Raises:
          InputError: :data:`MAX_DRAWS` draws in a row were refused (the last reason).
        """
        last = ""
        for _ in range(MAX_DRAWS):
            try:
                if self.sampler is not None:
                    run = self.sampler.run(int(rng.integers(self.sampler.total)))
                    if run.scenario is None:
                        last = run.error
                        continue
                    return self.compiled(
                        self._overridden(run.scenario, self.control_rate_hz, self.duration)
                    )
                return self._perturbed(rng)
            except InputError as error:
                last = str(error)
        raise InputError(f"no valid scene in {MAX_DRAWS} draws; the last: {last}")

    def _perturbed(self, rng: np.random.Generator) -> Scene:
        """The base scene with the start moved in the ``start_noise`` disc (module docstring)."""
        base = self.base_scene
        if self.start_noise == 0:
            return base
        radius = self.start_noise * math.sqrt(float(rng.uniform()))
        bearing = float(rng.uniform(0.0, 2.0 * math.pi))
        heading = float(rng.uniform(-180.0, 180.0))
        start = self.base.start
        moved = StartConfig(
            x=round(start.x + radius * math.cos(bearing), 9),
            y=round(start.y + radius * math.sin(bearing), 9),
            theta_deg=round(heading, 6),
        )
        return dataclasses.replace(base, problem=self.with_start(base.problem, moved))
