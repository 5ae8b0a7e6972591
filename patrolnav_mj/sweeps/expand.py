"""Expand a sweep specification into its runs, deterministically in the seed, on demand.

:func:`expand` validates the base scenario once and returns a :class:`Plan`; a run is
made only when asked for (:meth:`Plan.run`), so each worker expands its own chunk and a
sweep starts at once. Run ``i`` is grid point ``i // samples`` (the grid axes in file
order, the last varying fastest) and random draw ``i % samples``; its random values come from
``numpy.random.default_rng(SeedSequence([seed, i]))`` alone, so a run does not
depend on the chunking, the order or the machine that expands it. Generated
obstacles are placed by rejection, like
:func:`patrolnav_mj.scenarios.random_scenarios.random_scenario`: at least
``path_clearance`` from the base scenario's certified path samples, clear of the
start and of each other (:mod:`patrolnav_mj.sweeps.obstacle_placement`). Each run's
scenario gets a canonical hash: SHA-256 of its canonical TOML
(:func:`patrolnav_mj.scenarios.files.dump_scenario`, name and description left out) and
what runs it (the mode and the kinematic model).
"""

from __future__ import annotations

import dataclasses
import hashlib
import math
from collections.abc import Iterator, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any, overload

import numpy as np

from controllers.scenario.config import Scenario
from controllers.support.errors import InputError
from patrolnav_mj.sweeps.obstacle_placement import (
    OBSTACLE_GAP,
    START_CLEARANCE,
    _Attempts,
    _BudgetSpentError,
    _place_obstacles,
    draw,
)
from patrolnav_mj.sweeps.spec import (
    AxisValue,
    Distribution,
    SweepSpec,
    SweepSpecError,
)

__all__ = [
    "OBSTACLE_GAP",
    "PROBE_ATTEMPTS",
    "PROBE_RUNS",
    "START_CLEARANCE",
    "Plan",
    "Run",
    "Runs",
    "canonical_hash",
    "draw",
    "expand",
    "load_base",
    "probe_placement",
]


@dataclass(frozen=True)
class Run:
    """One run of a sweep.

    Attributes:
      index: the run's number in the sweep (0-based).
      scenario: the scenario to run, or ``None`` when it could not be generated.
      params: the axis values of this run (dotted key -> value), and ``obstacles.count``.
      scenario_hash: the canonical hash (hex) of ``scenario`` and the mode.
      error: why the scenario could not be generated (empty when it could).
    """

    index: int
    scenario: Scenario | None
    params: dict[str, Any]
    scenario_hash: str
    error: str = ""


@dataclass(frozen=True)
class Plan:
    """A sweep's runs, expanded on demand: run ``i`` is :meth:`run` ``(i)``, a pure function.

    Nothing is expanded when a plan is made (beyond the base scenario's validation, once):
    a worker expands the runs of its own chunk (:meth:`chunk_runs`), so a sweep starts at
    once, and ``--resume`` expands only the chunks it runs. ``fixed`` holds runs given
    ahead (a folder of scenario files, or a benchmark's hand-picked runs) instead.

    Attributes:
      spec: the sweep specification.
      base: the base scenario with the spec's duration (``None`` with ``fixed`` runs).
      path_samples: the base path's certified samples, shape ``(N, 2)`` (m); obstacles are
        placed at least ``path_clearance`` from them.
      param_keys: the parameter columns, in order (the same for every run).
      total: the number of runs.
      fixed: the runs, when given ahead (else empty).
    """

    spec: SweepSpec
    base: Scenario | None
    path_samples: np.ndarray
    param_keys: tuple[str, ...]
    total: int
    fixed: tuple[Run, ...] = ()

    @classmethod
    def of_runs(cls, spec: SweepSpec, runs: tuple[Run, ...], param_keys: tuple[str, ...]) -> Plan:
        """A plan of runs given ahead (their ``index`` must be their position)."""
        return cls(spec, None, np.zeros((0, 2)), param_keys, len(runs), runs)

    def run(self, index: int) -> Run:
        """Run ``index`` (0-based): deterministic in the seed and ``index`` alone."""
        if not 0 <= index < self.total:
            raise IndexError(f"run {index} of a sweep of {self.total} runs")
        if self.fixed:
            return self.fixed[index]
        assert self.base is not None
        spec = self.spec
        point = _grid_point(spec.grid_axes(), index // spec.samples)
        rng = np.random.default_rng(np.random.SeedSequence([spec.seed, index]))
        return _make_run(spec, self.base, self.path_samples, index, point, rng, self.param_keys)

    @property
    def runs(self) -> Runs:
        """Every run, as a lazy sequence (each expanded when read)."""
        return Runs(self)

    @property
    def chunk_count(self) -> int:
        """The number of chunks of ``spec.chunk_size`` runs (one part file each)."""
        return -(-self.total // self.spec.chunk_size)

    def chunk_range(self, chunk: int) -> range:
        """The run indices of chunk ``chunk``."""
        size = self.spec.chunk_size
        return range(chunk * size, min(self.total, (chunk + 1) * size))

    def chunk_runs(self, chunk: int) -> tuple[Run, ...]:
        """The runs of chunk ``chunk``, expanded now."""
        return tuple(self.run(index) for index in self.chunk_range(chunk))


class Runs(Sequence[Run]):
    """The runs of a :class:`Plan` as a sequence; each run is expanded when read."""

    def __init__(self, plan: Plan) -> None:
        self.plan = plan

    def __len__(self) -> int:
        return self.plan.total

    @overload
    def __getitem__(self, item: int) -> Run: ...

    @overload
    def __getitem__(self, item: slice) -> tuple[Run, ...]: ...

    def __getitem__(self, item: int | slice) -> Run | tuple[Run, ...]:
        if isinstance(item, slice):
            return tuple(self.plan.run(i) for i in range(*item.indices(self.plan.total)))
        index = item + self.plan.total if item < 0 else item
        return self.plan.run(index)

    def __iter__(self) -> Iterator[Run]:
        return (self.plan.run(index) for index in range(self.plan.total))


def canonical_hash(scenario: Scenario, variant: str = "mujoco") -> str:
    """SHA-256 (hex) of the scenario's canonical TOML (name, description left out) and variant.

    ``variant``: what runs it (:attr:`SweepSpec.variant`: ``mujoco``,
    ``kinematic/integrator``, ``kinematic/unicycle``).
    """
    from patrolnav_mj.scenarios.files import dump_scenario

    anonymous = dataclasses.replace(scenario, name="run", description="")
    text = f"# mode {variant}\n" + dump_scenario(anonymous)
    return hashlib.sha256(text.encode()).hexdigest()


def load_base(spec: SweepSpec) -> Scenario:
    """The base scenario: a built-in name or a file (one-line errors naming the spec)."""
    from patrolnav_mj.scenarios.files import load_scenario

    assert spec.base is not None
    try:
        return load_scenario(spec.base)
    except InputError as error:
        raise SweepSpecError(f"{spec.source}: base: {error}") from None


PROBE_ATTEMPTS = 20_000
"""The placement attempts (all runs together) the feasibility probe may spend (a work budget).

Before a sweep with generated obstacles starts, :func:`probe_placement` expands runs 0, 1,
... until one places all its obstacles; if none does within this many attempts, the spec
is refused in one line (its obstacles do not fit), before anything is written."""

PROBE_RUNS = 16
"""The most runs the feasibility probe expands."""


def expand(spec: SweepSpec) -> Plan:
    """The sweep's plan: every run, expanded on demand (deterministic in ``spec.seed``).

    The base scenario is validated here, once (every check of ``patrolnav validate``); a
    base that fails is a :class:`SweepSpecError`. No run is expanded: :meth:`Plan.run`
    makes run ``i``. A run whose generated scenario cannot be built (obstacles that do
    not fit) carries the reason instead; it is recorded as an ``invalid`` row.
    """
    if spec.scenarios is not None:
        return _expand_folder(spec)
    base = load_base(spec)
    if spec.duration_s is not None:
        base = dataclasses.replace(base, duration_s=spec.duration_s)
    samples = np.zeros((0, 2))
    if spec.obstacles is not None or spec.axes:
        from patrolnav_mj.scenarios.validation import validated_problem

        try:
            problem = validated_problem(base, source=f"{spec.source}: base")
        except InputError as error:
            raise SweepSpecError(str(error)) from None
        samples = problem.path_samples if problem.path_samples is not None else samples
    keys = [*spec.axes]
    if spec.obstacles is not None:
        keys += [f"obstacles.{key}" for key in spec.obstacles.values]
    keys.append("obstacles.count_placed")
    return Plan(spec, base, np.asarray(samples, float), tuple(keys), spec.grid_size * spec.samples)


def probe_placement(plan: Plan, budget: int = PROBE_ATTEMPTS) -> None:
    """Refuse (one line) a spec whose generated obstacles cannot be placed.

    Expands runs 0, 1, ... (at most :data:`PROBE_RUNS`) with ``budget`` placement attempts
    in all, and returns at the first run that places every obstacle. The work is counted
    in attempts, not seconds: ``attempts = 100000`` with obstacles that cannot fit ends
    after ``budget`` attempts, whatever the machine.

    Raises:
      SweepSpecError: no probed run placed its obstacles within the budget.
    """
    spec = plan.spec
    if plan.fixed or spec.obstacles is None or plan.total == 0:
        return
    assert plan.base is not None
    counter = _Attempts(budget)
    tried = 0
    last = ""
    for index in range(min(plan.total, PROBE_RUNS)):
        point = _grid_point(spec.grid_axes(), index // spec.samples)
        rng = np.random.default_rng(np.random.SeedSequence([spec.seed, index]))
        try:
            run = _make_run(
                spec, plan.base, plan.path_samples, index, point, rng, plan.param_keys, counter
            )
        except _BudgetSpentError:
            break
        tried += 1
        if run.error == "":
            return
        last = run.error
    what = f"runs 0-{tried - 1} each failed: {last}" if tried else "run 0 did not finish"
    raise SweepSpecError(
        f"{spec.source}: obstacles: the generated obstacles cannot be placed: {what}; "
        f"{counter.used} placement attempts spent (the probe's budget is {budget}); make "
        "them smaller or fewer, the distances wider, or path_clearance smaller"
    )


def _grid_point(grids: list[tuple[str, tuple[Any, ...]]], number: int) -> dict[str, Any]:
    point = {}
    for key, values in reversed(grids):
        number, position = divmod(number, len(values))
        point[key] = values[position]
    return point


def _value(key: str, value: AxisValue, point: dict[str, Any], rng: np.random.Generator) -> Any:
    if isinstance(value, tuple):
        return point[key]
    if isinstance(value, Distribution):
        return draw(value, rng)
    return value


def _make_run(
    spec: SweepSpec,
    base: Scenario,
    path_samples: np.ndarray,
    index: int,
    point: dict[str, Any],
    rng: np.random.Generator,
    keys: tuple[str, ...],
    counter: _Attempts | None = None,
) -> Run:
    params: dict[str, Any] = {key: None for key in keys}
    for key, value in spec.axes.items():
        params[key] = _value(key, value, point, rng)
    scenario = _apply_axes(base, params, spec, index)
    if params.get("robot.mjcf") is not None:
        try:
            scenario = _with_robot_model(scenario, params)
        except InputError as failure:
            return Run(index, None, params, canonical_hash(scenario, spec.variant), str(failure))
    error = ""
    if spec.obstacles is not None:
        generator = spec.obstacles
        chosen = {
            f"obstacles.{key}": _value(f"obstacles.{key}", value, point, rng)
            for key, value in generator.values.items()
            if not isinstance(value, Distribution) or key == "count"
        }
        params.update(chosen)
        count = int(params["obstacles.count"])
        obstacles, error, drawn = _place_obstacles(
            scenario, path_samples, count, generator, chosen, rng, counter or _Attempts(None)
        )
        for key, value in drawn.items():
            params[key] = value
        kept = scenario.obstacles if generator.keep_base else ()
        scenario = dataclasses.replace(scenario, obstacles=(*kept, *obstacles))
    params["obstacles.count_placed"] = len(scenario.obstacles)
    if error:
        return Run(index, None, params, canonical_hash(scenario, spec.variant), error)
    return Run(index, scenario, params, canonical_hash(scenario, spec.variant))


def _with_robot_model(scenario: Scenario, params: dict[str, Any]) -> Scenario:
    """The run's robot read from its ``robot.mjcf`` axis value (an absolute path).

    The sizes come from the model (:func:`patrolnav_mj.robots.config.configured`); an
    axis that also sets one of them is refused for that run, as a scenario file is.
    """
    from patrolnav_mj.robots.config import configured

    given = {key.split(".", 1)[1] for key, value in params.items() if key.startswith("robot.")}
    given.discard("mjcf")
    robot = configured(scenario.robot, folder=None, given=given, where="axes.robot")
    return dataclasses.replace(scenario, robot=robot)


def _apply_axes(base: Scenario, params: dict[str, Any], spec: SweepSpec, index: int) -> Scenario:
    sections: dict[str, dict[str, Any]] = {"start": {}, "control": {}, "robot": {}}
    top: dict[str, Any] = {}
    for key, value in params.items():
        if key.startswith("obstacles.") or value is None:
            continue
        if key == "duration_s":
            top["duration_s"] = float(value)
        elif key in ("start.radius", "start.bearing_deg"):
            continue
        elif key == "robot.mjcf":
            sections["robot"]["mjcf"] = str(value)
            sections["robot"].update(getattr(value, "hints", ()))  # a model table's hints
        else:
            section, name = key.split(".", 1)
            sections[section][name] = value
    if "start.radius" in params and params["start.radius"] is not None:
        radius, bearing = float(params["start.radius"]), math.radians(params["start.bearing_deg"])
        sections["start"]["x"] = round(radius * math.cos(bearing), 9)
        sections["start"]["y"] = round(radius * math.sin(bearing), 9)
    replaced = {
        section: dataclasses.replace(getattr(base, section), **values)
        for section, values in sections.items()
        if values
    }
    return dataclasses.replace(
        base,
        name=f"{spec.name}-{index:06d}",
        description=f"sweep {spec.name} run {index}",
        **replaced,
        **top,
    )


def _expand_folder(spec: SweepSpec) -> Plan:
    from patrolnav_mj.scenarios.files import load_scenario

    assert spec.scenarios is not None
    files = sorted(p for p in Path(spec.scenarios).iterdir() if p.suffix == ".toml")
    if not files:
        raise SweepSpecError(f"{spec.source}: scenarios: no .toml files in {spec.scenarios}")
    runs = []
    for index, path in enumerate(files):
        try:
            scenario = load_scenario(str(path))
        except InputError as error:
            raise SweepSpecError(f"{spec.source}: scenarios: {error}") from None
        if spec.duration_s is not None:
            scenario = dataclasses.replace(scenario, duration_s=spec.duration_s)
        params = {"source": path.name}
        runs.append(Run(index, scenario, params, canonical_hash(scenario, spec.variant)))
    return Plan.of_runs(spec, tuple(runs), ("source",))
