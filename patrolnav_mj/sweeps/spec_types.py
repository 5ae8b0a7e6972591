"""What a sweep specification holds: its limits, the keys it may vary, the parsed spec.

The limits (runs, grid values, obstacles, magnitudes, nesting), the keys an axis and
the ``[obstacles]`` generator may take and their kinds, and the frozen values that
:func:`patrolnav_mj.sweeps.spec.parse_spec` makes: :class:`SweepSpec`, its
:class:`Distribution` and :class:`ObstacleAxes`, and the one-line
:class:`SweepSpecError`.
"""

from __future__ import annotations

import hashlib
import json
import math
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Self

from controllers.scenario.schema import axis_keys
from controllers.support.errors import InputError

MAX_RUNS = 1_000_000
"""Most runs one sweep may expand to."""

MAX_SPEC_BYTES = 1_000_000
MAX_GRID_VALUES = 10_000
MAX_OBSTACLES = 16
"""Most generated obstacles per scenario."""

DISTRIBUTIONS = ("uniform", "loguniform", "normal", "integers", "choice")

MAX_MAGNITUDE = 1e9
"""Largest magnitude of a number in a spec (m, degrees, gains): far beyond any scene, and
small enough that every draw and every difference of two values stays finite."""

SEMI_AXIS_RANGE = (1e-3, 1e3)
"""Generated obstacles' semi-axes (m): from a millimetre to a kilometre."""

MAX_DEPTH = 32
"""Deepest nesting of tables and arrays in a spec (the format needs 4)."""

AXIS_KEYS: dict[str, str] = {
    **axis_keys(),
    "start.radius": "number",
    "start.bearing_deg": "number",
}
"""The keys an axis may vary and their kinds: the scenario keys whose schema entry names an
axis kind (:func:`controllers.scenario.schema.axis_keys`), and two of the sweep's own.
``robot.mjcf``: robot model files (relative to
the spec's folder; each run's sizes are read from its model, ``docs/robots.md``).
``start.radius`` and ``start.bearing_deg``
(degrees) place the start in polar coordinates; they go together and replace
``start.x``/``start.y``."""

OBSTACLE_KEYS: dict[str, str] = {
    "count": "count",
    "semi_major": "positive",
    "semi_minor": "positive",
    "distance": "number",
    "bearing_deg": "number",
    "angle_deg": "number",
    "speed": "speed",
    "heading_deg": "number",
}
"""The per-obstacle keys of ``[obstacles]`` that take values (scalar, grid or distribution).

``speed`` (m/s, >= 0; 0: static) moves each generated obstacle at that constant velocity
(``motion = { kind = "linear" }``) towards ``heading_deg`` (degrees; default: towards
the origin, across the path); ``validate`` decides each run's obstacles as a file's
(``docs/safety.md``, "Moving obstacles"): an obstacle faster than the guarantee allows
makes its run ``invalid`` with the reason."""

MAX_OBSTACLE_SPEED = 100.0
"""Fastest generated obstacle (m/s) a spec may ask for (``validate`` refuses far less)."""

OBSTACLE_OPTIONS = {"space", "keep_base", "path_clearance", "attempts"}
"""The plain options of ``[obstacles]``."""

TOP_KEYS = {
    "name",
    "description",
    "base",
    "scenarios",
    "seed",
    "samples",
    "duration_s",
    "mode",
    "model",
    "controller",
    "chunk_size",
    "axes",
    "obstacles",
}

RULES = ("robust", "rule14", "paper")  # "paper": the old name of "rule14", still read
MODES = ("mujoco", "kinematic")
MODELS = ("integrator", "unicycle")


class SweepSpecError(InputError):
    """A sweep specification was rejected (one line naming the file and the key)."""


MODEL_HINTS = ("base_body", "left_wheels", "right_wheels", "forward")
"""The ``[robot]`` hints a ``robot.mjcf`` axis value may carry (``docs/robots.md``)."""


class ModelFile(str):
    """A ``robot.mjcf`` axis value: the model's absolute path, with the hints it needs.

    A plain ``"file.xml"`` has no hints; ``{ file = "file.xml", forward = "-y" }`` carries
    ``(("forward", "-y"),)``. As a ``str`` it is the path (the rows' column); the hints
    go into the run's ``[robot]`` section (and its ``scenario_toml``).
    """

    hints: tuple[tuple[str, str | tuple[str, ...]], ...]

    def __new__(cls, path: str, hints: tuple[tuple[str, str | tuple[str, ...]], ...] = ()) -> Self:
        """The path ``path`` carrying ``hints`` (``(name, value)`` pairs of :data:`MODEL_HINTS`)."""
        made = super().__new__(cls, path)
        made.hints = tuple(hints)
        return made

    def __reduce__(self) -> tuple[type, tuple[str, tuple[tuple[str, object], ...]]]:
        """Pickled with its hints (the processes backend sends the plan to its workers)."""
        return (ModelFile, (str(self), self.hints))


@dataclass(frozen=True)
class Distribution:
    """A random axis: ``kind`` in :data:`DISTRIBUTIONS` and its parameters."""

    kind: str
    values: tuple[Any, ...]


AxisValue = float | int | str | bool | Distribution | tuple[Any, ...]
"""A scalar (constant), a tuple (grid values) or a :class:`Distribution`."""


@dataclass(frozen=True)
class ObstacleAxes:
    """The ``[obstacles]`` generator: per-key values and the placement options."""

    values: dict[str, AxisValue]
    space: str = "cspace"
    keep_base: bool = False
    path_clearance: float = 0.3
    attempts: int = 200


@dataclass(frozen=True)
class SweepSpec:
    """A parsed sweep specification.

    Attributes:
      name: the sweep's name (runs are ``name-000000``, ...).
      source: the file, for messages.
      folder: the spec's folder (relative paths are read from it).
      base: a built-in scenario name or a file path (``None`` in folder mode).
      scenarios: the folder of scenario files (folder mode), else ``None``.
      seed: the random axes' seed.
      samples: random draws per grid point.
      duration_s: duration override (s), or ``None``.
      mode: ``"mujoco"`` or ``"kinematic"``.
      model: the kinematic model.
      chunk_size: runs per part file.
      axes: dotted key -> value (scalar, grid tuple or distribution), in file order.
      obstacles: the obstacle generator, or ``None``.
      text: the spec's text (hashed into the dataset's manifest).
    """

    name: str
    source: str
    folder: Path
    base: str | None
    scenarios: Path | None
    seed: int = 0
    samples: int = 1
    duration_s: float | None = None
    mode: str = "mujoco"
    model: str = "integrator"
    chunk_size: int = 16
    description: str = ""
    axes: dict[str, AxisValue] = field(default_factory=dict)
    obstacles: ObstacleAxes | None = None
    text: str = ""

    @property
    def digest(self) -> str:
        """SHA-256 of what decides the rows: the spec's text and the mode (hex)."""
        document = {"text": self.text, "mode": self.mode, "model": self.model}
        return hashlib.sha256(json.dumps(document, sort_keys=True).encode()).hexdigest()

    def grid_axes(self) -> list[tuple[str, tuple[Any, ...]]]:
        """``(key, values)`` of every grid axis (``obstacles.<key>`` for the generator's)."""
        grids = [(key, value) for key, value in self.axes.items() if isinstance(value, tuple)]
        if self.obstacles is not None:
            grids += [
                (f"obstacles.{key}", value)
                for key, value in self.obstacles.values.items()
                if isinstance(value, tuple)
            ]
        return grids

    @property
    def variant(self) -> str:
        """What runs a scenario: ``mujoco`` or ``kinematic/<model>``."""
        if self.mode == "kinematic":
            return f"kinematic/{self.model}"
        return "mujoco"

    @property
    def grid_size(self) -> int:
        """Number of grid points (1 without grid axes)."""
        return math.prod(len(values) for _, values in self.grid_axes())

    def with_mode(self, mode: str | None, model: str | None = None) -> SweepSpec:
        """The spec with its mode (and kinematic model) replaced where given."""
        from dataclasses import replace

        return replace(self, mode=mode or self.mode, model=model or self.model)
