"""Video settings and their one check, shared by scenario files and the command line.

The ``[render]`` table of a scenario and the options of ``patrolnav render`` are
checked by :func:`render_problem` (the limits in one place); the video layer
(:mod:`patrolnav_mj.video`) consumes :class:`RenderSettings`.
"""

from __future__ import annotations

import os
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING, Any

from controllers.support.errors import InputError
from patrolnav_mj.support.atomic import check_output_target

if TYPE_CHECKING:
    from controllers.scenario.resolved import ResolvedScenario

CAMERA_CHOICES = ("overview", "chase", "follow")
"""Cameras a video can be rendered from (defined in ``models/scene.xml`` and ``robot.xml``)."""

PRESETS = ("cpu", "default")
SIZE_RANGE = (16, 4096)
"""Frame width and height (pixels); both even (h264 with yuv420p)."""

FPS_RANGE = (1, 120)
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
    """

    width: int = 640
    height: int = 480
    fps: int = 30
    camera: str = "overview"
    preset: str = "cpu"

    def __post_init__(self) -> None:
        problem = render_problem(self.width, self.height, self.fps, self.camera, key="--")
        if problem:
            raise InputError(problem)
        if self.preset not in PRESETS:
            raise InputError(f"unknown render preset {self.preset!r} (cpu or default)")


def settings_from_scenario(problem: ResolvedScenario, **overrides: object) -> RenderSettings:
    """The scenario's ``[render]`` defaults with command-line overrides (``None`` = keep)."""
    render = problem.scenario.render
    values = {
        "width": render.width,
        "height": render.height,
        "fps": render.fps,
        "camera": render.camera,
    }
    values.update({k: v for k, v in overrides.items() if v is not None})
    return RenderSettings(**values)
