"""Video settings and their one check, shared by scenario files and the command line.

The ``[render]`` table of a scenario and the options of ``patrolnav render`` are
checked by :func:`render_problem` (the limits in one place); the video layer
(:mod:`patrolnav_mj.video`) consumes :class:`RenderSettings`.

The overview camera's framing (:func:`fit_camera`) lives here too: the scene
builder (:mod:`patrolnav_mj.mujoco.scene`) places the camera on the scenario's
content with it, and the video layer re-fits it to the recorded trajectory and
the video's aspect and layout. Units: metres, degrees where named ``_deg``.
"""

from __future__ import annotations

import math
import os
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from controllers.scenario.config import RenderConfig
from controllers.scenario.schema import key_of
from controllers.support.errors import InputError
from patrolnav_mj.support.atomic import check_output_target

if TYPE_CHECKING:
    from controllers.scenario.resolved import ResolvedScenario

CAMERA_CHOICES = key_of(RenderConfig, "camera").choices
"""Cameras a video can be rendered from (defined in ``models/scene.xml`` and ``robot.xml``;
the schema's choices)."""

PRESETS = ("cpu", "default")
SIZE_RANGE = tuple(int(end) for end in key_of(RenderConfig, "width").bounds)
"""Frame width and height (pixels); both even (h264 with yuv420p); the schema's range."""

FPS_RANGE = tuple(int(end) for end in key_of(RenderConfig, "fps").bounds)
VIDEO_SUFFIX = ".mp4"


def video_target(output: str | os.PathLike[str]) -> Path:
    """The checked video path: writable (:func:`check_output_target`) and an ``.mp4``."""
    target = check_output_target(output)
    if target.suffix.lower() != VIDEO_SUFFIX:
        raise InputError(f"{target}: the video must be an {VIDEO_SUFFIX} file")
    return target


def render_problem(width: Any, height: Any, fps: Any, camera: Any, *, key: str) -> str | None:
    """What is wrong with these video settings, as one line, or ``None``.

    Args:
      width: frame width (pixels).
      height: frame height (pixels).
      fps: frames per simulated second.
      camera: a camera name.
      key: prefix of the option names in the message (``"--"`` on the command
        line, ``"<file>: render."`` for a scenario file).
    """
    low, high = SIZE_RANGE
    for name, value in (("width", width), ("height", height)):
        if isinstance(value, bool) or not isinstance(value, int) or not low <= value <= high:
            return f"{key}{name} must be an integer in [{low}, {high}], got {value}"
        if value % 2:
            return f"{key}{name} must be even (h264 video), got {value}"
    low, high = FPS_RANGE
    if isinstance(fps, bool) or not isinstance(fps, int) or not low <= fps <= high:
        return f"{key}fps must be an integer in [{low}, {high}], got {fps}"
    if camera not in CAMERA_CHOICES:
        return f"{key}camera: unknown camera {camera!r} (choose from {', '.join(CAMERA_CHOICES)})"
    return None


@dataclass(frozen=True)
class RenderSettings:
    """Video options, validated before any work (one-line errors).

    Attributes:
      width, height: pixels (even: h264 with yuv420p needs it), 16..4096.
      fps: frames per simulated second, 1..120.
      camera: one of ``CAMERA_CHOICES``.
      preset: ``"cpu"`` (no shadows/reflections/multisampling/skybox) or ``"default"``
        (MuJoCo's visual settings from the model).
      inset: with the overview camera, a close-up of the robot (the chase camera) in a
        corner the content leaves free.
      legend: the caption bar (time, speed, what the controller does) and the legend strip.
    """

    width: int = 640
    height: int = 480
    fps: int = 30
    camera: str = "overview"
    preset: str = "cpu"
    inset: bool = True
    legend: bool = True

    def __post_init__(self) -> None:
        problem = render_problem(self.width, self.height, self.fps, self.camera, key="--")
        if problem:
            raise InputError(problem)
        if self.preset not in PRESETS:
            raise InputError(f"unknown render preset {self.preset!r} (cpu or default)")
        for name in ("inset", "legend"):
            if not isinstance(getattr(self, name), bool):
                raise InputError(f"render setting {name} must be true or false")


def settings_from_scenario(problem: ResolvedScenario, **overrides: object) -> RenderSettings:
    """The scenario's ``[render]`` defaults with command-line overrides (``None`` = keep)."""
    render = problem.scenario.render
    values: dict[str, Any] = {
        "width": render.width,
        "height": render.height,
        "fps": render.fps,
        "camera": render.camera,
    }
    values.update({k: v for k, v in overrides.items() if v is not None})
    return RenderSettings(**values)


OVERVIEW_FOVY_DEG = 45.0
"""Vertical field of view of the overview camera."""

OVERVIEW_TILT_DEG = 20.0
"""The overview camera looks down, tilted this far from the vertical towards +y."""


def overview_rotation(tilt_deg: float = OVERVIEW_TILT_DEG) -> np.ndarray:
    """The overview camera's axes as the columns of a ``(3, 3)`` world rotation.

    Column 0 is the image's right (world +x), column 1 its up, column 2 points back
    from the scene (MuJoCo cameras look along their ``-z``): the camera looks down,
    tilted ``tilt_deg`` from the vertical towards world ``+y``.
    """
    tilt = math.radians(tilt_deg)
    return np.array(
        [
            [1.0, 0.0, 0.0],
            [0.0, math.cos(tilt), -math.sin(tilt)],
            [0.0, math.sin(tilt), math.cos(tilt)],
        ]
    )


@dataclass(frozen=True)
class Window:
    """Where content may appear in the image, as fractions of its width and height.

    ``left < right`` from the image's left edge, ``top < bottom`` from its top edge.
    """

    left: float = 0.0
    right: float = 1.0
    top: float = 0.0
    bottom: float = 1.0


def fit_camera(
    points: np.ndarray,
    rotation: np.ndarray,
    fovy_deg: float,
    aspect: float,
    window: Window = Window(),
    *,
    near: float = 0.5,
) -> np.ndarray:
    """The closest camera position whose image holds every point inside ``window``.

    For a fixed orientation the condition "point ``i`` projects inside the window"
    is linear in the camera position, per image axis: with ``q = R^T p`` (the point in
    the camera's axes), a camera at ``R c`` sees it at ``(q_x - c_x) / (c_z - q_z)``
    horizontally, which must lie in ``[lo, hi]``. The smallest feasible distance
    ``c_z`` of each axis has a closed form,
    ``(max(q_x - hi d) - min(q_x - lo d)) / (hi - lo)`` with ``d = -q_z``, and the
    lateral offset centres the content in the window. Exact, no search.

    Args:
      points: world points ``(N, 3)`` (m), N >= 1.
      rotation: the camera axes as columns ``(3, 3)`` (:func:`overview_rotation`).
      fovy_deg: vertical field of view (deg).
      aspect: image width / height.
      window: where the points must land (fractions of the image).
      near: every point at least this far in front of the camera (m).

    Returns:
      The camera position ``(3,)`` (m, world).
    """
    points = np.asarray(points, dtype=float).reshape(-1, 3)
    q = points @ rotation  # the points in the camera's axes
    depth = -q[:, 2]
    tan_half = math.tan(math.radians(fovy_deg) / 2)
    # slopes a / depth allowed on each axis (image y runs down, camera y up)
    horizontal = (
        (2 * window.left - 1) * aspect * tan_half,
        (2 * window.right - 1) * aspect * tan_half,
    )
    vertical = ((1 - 2 * window.bottom) * tan_half, (1 - 2 * window.top) * tan_half)
    distance = near - float(depth.min())
    for values, (lo, hi) in ((q[:, 0], horizontal), (q[:, 1], vertical)):
        needed = (float(np.max(values - hi * depth)) - float(np.min(values - lo * depth))) / (
            hi - lo
        )
        distance = max(distance, needed)
    lateral = []
    for values, (lo, hi) in ((q[:, 0], horizontal), (q[:, 1], vertical)):
        low = float(np.max(values - hi * (depth + distance)))
        high = float(np.min(values - lo * (depth + distance)))
        lateral.append((low + high) / 2)
    return rotation @ np.array([lateral[0], lateral[1], distance])
