"""Where the overview camera stands and where the inset goes, from what the video shows.

The overview camera keeps the orientation of the scene's (looking down, tilted
towards +y) and is moved to the closest position from which the *content* fits
the image's free window (between the caption bar and the legend strip, with a
margin): the path, every C-space ellipse and physical obstacle (at the height
of the prisms), the start and the whole recorded trajectory of the robot's body.
:func:`render_settings.fit_camera` solves that exactly (it is linear in the
camera position for a fixed orientation). Any scenario size and aspect is framed.

The close-up inset takes a corner of the window that the content leaves free:
for each corner the camera is moved back step by step (and the content pushed
away from that corner within the slack) until the projected content clears the
corner's rectangle; the corner needing the least step back wins. So the robot is
never under the inset, the caption or the legend.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from patrolnav_mj.mujoco.scene import OBSTACLE_HEIGHT
from patrolnav_mj.scenarios.render_settings import (
    OVERVIEW_FOVY_DEG,
    Window,
    fit_camera,
    overview_rotation,
)

ROBOT_HEIGHT_M = 0.12
"""Height of the robot's body above the floor (m): its top must be in view too."""

INSET_FRACTION = 0.34
"""The inset's width as a fraction of the frame's."""

MARGIN_FRACTION = 0.03
"""Free margin around the content, as a fraction of the frame's height."""

BACK_OFF_STEP = 1.03
"""Each try to free a corner moves the camera back by 3 %."""

BACK_OFF_TRIES = 60


@dataclass(frozen=True)
class Content:
    """World points ``(N, 3)`` (m) a fixed camera must keep in view.

    Built by :func:`content_points`.
    """

    points: np.ndarray


def content_points(
    path: np.ndarray,
    outlines: list[np.ndarray],
    tops: list[np.ndarray],
    trajectory: np.ndarray,
    body_radius: float,
) -> Content:
    """The content of an overview: path, obstacles and the robot's whole trajectory.

    Args:
      path: samples of the path ``(M, 2)`` (m).
      outlines: floor outlines ``(n_i, 2)`` (the C-space ellipses).
      tops: outlines ``(n_i, 2)`` of the prisms' tops (the physical obstacles).
      trajectory: the robot's axle centre and controlled point ``(K, 2)`` (m), any
        subsampling finer than ``body_radius``.
      body_radius: how far the body reaches around a trajectory point (m).
    """
    floor = [path, *outlines]
    pieces = [np.column_stack([p, np.zeros(len(p))]) for p in floor if len(p)]
    pieces += [np.column_stack([p, np.full(len(p), OBSTACLE_HEIGHT)]) for p in tops if len(p)]
    angles = np.linspace(0.0, 2 * np.pi, 8, endpoint=False)
    ring = body_radius * np.column_stack([np.cos(angles), np.sin(angles)])
    around = (trajectory[:, None, :] + ring[None, :, :]).reshape(-1, 2)
    for height in (0.0, ROBOT_HEIGHT_M):
        pieces.append(np.column_stack([around, np.full(len(around), height)]))
    return Content(np.vstack(pieces))


@dataclass(frozen=True)
class Box:
    """A rectangle of the image (pixels, top-left origin)."""

    left: int
    top: int
    width: int
    height: int


@dataclass(frozen=True)
class OverviewFrame:
    """The overview camera's pose and the inset's place.

    Attributes:
      position: the camera's world position ``(3,)`` (m).
      rotation: its axes as columns ``(3, 3)``.
      fovy_deg: vertical field of view.
      inset: where the close-up goes, or ``None``.
    """

    position: np.ndarray
    rotation: np.ndarray
    fovy_deg: float
    inset: Box | None


def content_window(width: int, height: int, top_px: int, bottom_px: int) -> Box:
    """The image's free window between a top bar and a bottom strip, less the margin."""
    margin = max(2, round(MARGIN_FRACTION * height))
    return Box(
        margin, top_px + margin, width - 2 * margin, height - top_px - bottom_px - 2 * margin
    )


def inset_size(width: int, height: int) -> tuple[int, int]:
    """The inset's ``(width, height)`` in pixels: 4:3, about a third of the frame wide."""
    inset_width = max(32, round(INSET_FRACTION * width)) // 2 * 2
    return inset_width, max(24, round(inset_width * 3 / 4)) // 2 * 2


def _corners(window: Box, size: tuple[int, int]) -> dict[str, Box]:
    w, h = size
    right, bottom = window.left + window.width - w, window.top + window.height - h
    return {
        "bottom-right": Box(right, bottom, w, h),
        "top-right": Box(right, window.top, w, h),
        "bottom-left": Box(window.left, bottom, w, h),
        "top-left": Box(window.left, window.top, w, h),
    }


def _fraction_window(window: Box, width: int, height: int) -> Window:
    return Window(
        window.left / width,
        (window.left + window.width) / width,
        window.top / height,
        (window.top + window.height) / height,
    )


def frame_overview(
    content: Content,
    width: int,
    height: int,
    *,
    top_px: int = 0,
    bottom_px: int = 0,
    inset: bool = False,
) -> OverviewFrame:
    """The overview camera for ``content`` in a ``width`` x ``height`` image.

    Args:
      content: what must stay in view (:func:`content_points`).
      width: the image's width (pixels).
      height: the image's height (pixels).
      top_px: rows taken by the caption bar.
      bottom_px: rows taken by the legend strip.
      inset: also find a free corner for the close-up.
    """
    rotation = overview_rotation()
    fovy = OVERVIEW_FOVY_DEG
    window = content_window(width, height, top_px, bottom_px)
    fraction = _fraction_window(window, width, height)
    points = content.points
    position = fit_camera(points, rotation, fovy, width / height, fraction)
    if not inset:
        return OverviewFrame(position, rotation, fovy, None)
    size = inset_size(width, height)
    corners = _corners(window, size)
    q = points @ rotation
    depth = -q[:, 2]
    base = position @ rotation  # (lateral x, lateral y, distance) in the camera's axes
    tan_half = math.tan(math.radians(fovy) / 2)
    focal = 0.5 * height / tan_half
    slopes_x = ((2 * fraction.left - 1) * tan_half * width / height,
                (2 * fraction.right - 1) * tan_half * width / height)  # fmt: skip
    slopes_y = ((1 - 2 * fraction.bottom) * tan_half, (1 - 2 * fraction.top) * tan_half)
    for attempt in range(BACK_OFF_TRIES):
        distance = base[2] * BACK_OFF_STEP**attempt
        ranges = []
        for values, (lo, hi) in ((q[:, 0], slopes_x), (q[:, 1], slopes_y)):
            ranges.append(
                (
                    float(np.max(values - hi * (depth + distance))),
                    float(np.min(values - lo * (depth + distance))),
                )
            )
        for name, box in corners.items():
            # push the content away from the corner, as far as the slack allows
            (x_low, x_high), (y_low, y_high) = ranges
            for blend in (0.0, 0.5, 1.0):
                centre_x, centre_y = (x_low + x_high) / 2, (y_low + y_high) / 2
                away_x = x_high if "right" in name else x_low
                away_y = y_high if "top" in name else y_low
                lateral_x = centre_x + blend * (away_x - centre_x)
                lateral_y = centre_y + blend * (away_y - centre_y)
                scale = focal / (depth + distance)
                u = 0.5 * width + (q[:, 0] - lateral_x) * scale
                v = 0.5 * height - (q[:, 1] - lateral_y) * scale
                clear = 3
                hit = (
                    (u > box.left - clear)
                    & (u < box.left + box.width + clear)
                    & (v > box.top - clear)
                    & (v < box.top + box.height + clear)
                )
                if not np.any(hit):
                    camera = rotation @ np.array([lateral_x, lateral_y, distance])
                    return OverviewFrame(camera, rotation, fovy, box)
    return OverviewFrame(position, rotation, fovy, None)  # nothing frees a corner: no inset
