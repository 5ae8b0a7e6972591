"""Expand a sweep specification into its runs, deterministically in the seed.

Run ``i`` is grid point ``i // samples`` (the grid axes in file order, the last
varying fastest) and random draw ``i % samples``; its random values come from
``numpy.random.default_rng(SeedSequence([seed, i]))`` alone, so a run does not
depend on the chunking, the order or the machine that expands it. Generated
obstacles are placed by rejection, like
:func:`patrolnav_mj.scenarios.random_scenarios.random_scenario`: at least
``path_clearance`` from the base scenario's certified path samples, clear of the
start and of each other. Each run's scenario gets a canonical hash: SHA-256 of
its canonical TOML (:func:`patrolnav_mj.scenarios.files.dump_scenario`, name and
description left out) and what runs it (the mode and the kinematic
model).
"""

from __future__ import annotations

import dataclasses
import hashlib
import math
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from controllers.geometry.obstacles import Ellipse
from controllers.scenario.config import ObstacleConfig, Scenario
from controllers.support.errors import InputError
from patrolnav_mj.sweeps.spec import (
    AxisValue,
    Distribution,
    ObstacleAxes,
    SweepSpec,
    SweepSpecError,
)

START_CLEARANCE = 0.3
"""A generated obstacle keeps at least this far (m, C-space) from the start."""

OBSTACLE_GAP = 0.3
"""Generated obstacles keep at least this far (m) from each other."""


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
    """An expanded sweep: the spec, the base scenario and every run's scenario."""

    spec: SweepSpec
    runs: tuple[Run, ...]
    param_keys: tuple[str, ...]
    """The parameter columns, in order (the same for every run)."""

    def chunks(self) -> list[tuple[Run, ...]]:
        """The runs cut into chunks of ``spec.chunk_size`` (one part file each)."""
        size = self.spec.chunk_size
        return [self.runs[k : k + size] for k in range(0, len(self.runs), size)]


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


def expand(spec: SweepSpec) -> Plan:
    """Every run of the sweep (deterministic in ``spec.seed``).

    The base scenario is validated first (every check of ``patrolnav validate``); a
    base that fails is a :class:`SweepSpecError`. A run whose generated scenario
    cannot be built (obstacles that do not fit) carries the reason instead; it is
    recorded as an ``invalid`` row.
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
    grids = spec.grid_axes()
    keys = [*spec.axes]
    if spec.obstacles is not None:
        keys += [f"obstacles.{key}" for key in spec.obstacles.values]
    keys.append("obstacles.count_placed")
    runs = []
    total = spec.grid_size * spec.samples
    for index in range(total):
        point = _grid_point(grids, index // spec.samples)
        rng = np.random.default_rng(np.random.SeedSequence([spec.seed, index]))
        runs.append(_make_run(spec, base, samples, index, point, rng, keys))
    return Plan(spec, tuple(runs), tuple(keys))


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


def draw(distribution: Distribution, rng: np.random.Generator) -> Any:
    """One value of a distribution (a Python scalar)."""
    kind, values = distribution.kind, distribution.values
    if kind == "choice":
        return values[int(rng.integers(len(values)))]
    low, high = values
    if kind == "uniform":
        return float(rng.uniform(low, high))
    if kind == "loguniform":
        return float(math.exp(rng.uniform(math.log(low), math.log(high))))
    if kind == "normal":
        return float(rng.normal(low, high))
    return int(rng.integers(low, high + 1))  # integers, inclusive


def _make_run(
    spec: SweepSpec,
    base: Scenario,
    path_samples: np.ndarray,
    index: int,
    point: dict[str, Any],
    rng: np.random.Generator,
    keys: list[str],
) -> Run:
    params: dict[str, Any] = {key: None for key in keys}
    for key, value in spec.axes.items():
        params[key] = _value(key, value, point, rng)
    scenario = _apply_axes(base, params, spec, index)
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
            scenario, path_samples, count, generator, chosen, rng
        )
        for key, value in drawn.items():
            params[key] = value
        kept = scenario.obstacles if generator.keep_base else ()
        scenario = dataclasses.replace(scenario, obstacles=(*kept, *obstacles))
    params["obstacles.count_placed"] = len(scenario.obstacles)
    if error:
        return Run(index, None, params, canonical_hash(scenario, spec.variant), error)
    return Run(index, scenario, params, canonical_hash(scenario, spec.variant))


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


def _place_obstacles(
    scenario: Scenario,
    path_samples: np.ndarray,
    count: int,
    generator: ObstacleAxes,
    chosen: dict[str, Any],
    rng: np.random.Generator,
) -> tuple[list[ObstacleConfig], str, dict[str, Any]]:
    """``count`` obstacles by rejection; ``(configs, error, the first one's drawn values)``."""
    start = np.array([[scenario.start.x, scenario.start.y]])
    placed: list[tuple[ObstacleConfig, Ellipse]] = []
    values = generator.values
    drawn: dict[str, Any] = {}
    for number in range(count):
        for _attempt in range(generator.attempts):
            sample = {
                key: draw(value, rng)
                if isinstance(value, Distribution)
                else chosen[f"obstacles.{key}"]
                for key, value in values.items()
                if key != "count"
            }
            semi_major = float(sample["semi_major"])
            semi_minor = float(sample.get("semi_minor", semi_major))
            semi_minor = min(semi_minor, semi_major)
            distance = float(sample["distance"])
            bearing = math.radians(float(sample.get("bearing_deg", rng.uniform(0, 360))))
            angle = float(sample.get("angle_deg", 0.0))
            center = (
                round(distance * math.cos(bearing), 6),
                round(distance * math.sin(bearing), 6),
            )
            axes = (round(semi_major, 6), round(semi_minor, 6))
            candidate = Ellipse.from_axes("c", center, axes, math.radians(angle))
            if len(path_samples) and np.min(candidate.distance(path_samples)) <= (
                generator.path_clearance
            ):
                continue
            if float(candidate.distance(start)[0]) <= START_CLEARANCE:
                continue
            if any(
                float(np.min(candidate.distance(other.boundary(128)))) <= OBSTACLE_GAP
                for _, other in placed
            ):
                continue
            config = ObstacleConfig(
                name=f"G{number + 1}",
                center=center,
                semi_axes=axes,
                angle_deg=round(angle, 4),
                space=generator.space,
            )
            placed.append((config, candidate))
            if number == 0:
                drawn = {
                    f"obstacles.{key}": float(value)
                    for key, value in sample.items()
                    if isinstance(values[key], Distribution)
                }
            break
        else:
            return (
                [c for c, _ in placed],
                f"could not place generated obstacle {number + 1} of {count} in "
                f"{generator.attempts} attempts (clear of the path, the start and the others)",
                drawn,
            )
    return [c for c, _ in placed], "", drawn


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
    return Plan(spec, tuple(runs), ("source",))
