"""The path drawn on the floor as dashes (the patrolled curve, under the trail)."""

from __future__ import annotations

import math

import numpy as np

from patrolnav_mj.video.coverage import TRAIL_HEIGHT_M, CameraPose, Coverage
from patrolnav_mj.video.glview import View
from patrolnav_mj.video.occlusion import Prisms, Silhouette, blend, outside_silhouette
from patrolnav_mj.video.trail import MOVING_RANGE_M, project

PATH_DASH_RGB = (26.0, 26.0, 26.0)
"""The path's dashes drawn at close range (the overview's markers' colour)."""

PATH_DASH_HALF_LENGTH_M = 0.02
"""Half a dash's length along the path (m): 4 cm dashes, one every marker (8 cm)."""

PATH_DASH_HALF_WIDTH_M = 0.005
"""Half a dash's width on the floor (m)."""

PATH_DASH_OPACITY = 0.8


def dash_vertices(centres: np.ndarray, tangents: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """One short segment along the path per centre, as one broken polyline.

    Args:
      centres: the dashes' centres on the path ``(M, 2)`` (m).
      tangents: the path's unit tangent there ``(M, 2)``.

    Returns:
      Vertices ``(3M, 3)`` (m, at ``TRAIL_HEIGHT_M``): each dash's two ends and a break,
      and which vertices are usable ``(3M,)`` (the breaks are not, so a segment joins
      only the two ends of one dash).
    """
    count = len(centres)
    half = PATH_DASH_HALF_LENGTH_M * np.nan_to_num(tangents)
    ends = np.stack([centres - half, centres + half, centres], axis=1).reshape(-1, 2)
    world = np.column_stack([ends, np.full(3 * count, TRAIL_HEIGHT_M)])
    usable = np.tile(np.array([True, True, False]), count)
    return world, usable


class PathDashes:
    """The path drawn as thin dashes on the floor by a camera close to the robot.

    At close range the scene's path markers (flat boxes sized for the overview) read as
    black blocks; a close view hides them (their geom group) and draws these instead:
    anti-aliased dashes 1 cm wide, re-projected at every frame, hidden by the obstacle
    prisms (computed, as for :class:`MovingTrail`) and kept off the robot's silhouette,
    drawn under the trail.

    Args:
      centres: the dashes' centres ``(M, 2)`` (m); tangents: the unit tangents ``(M, 2)``.
      view: where they are drawn; coverage: the rasteriser.
      prisms: the obstacles that may hide them.
    """

    def __init__(
        self,
        centres: np.ndarray,
        tangents: np.ndarray,
        view: View,
        coverage: Coverage,
        prisms: Prisms,
    ) -> None:
        self._world, self._usable = dash_vertices(centres, tangents)
        self._view, self._coverage, self._prisms = view, coverage, prisms
        self._prepared = prisms.prepare(self._world)

    def draw(
        self,
        frame: np.ndarray,
        pose: CameraPose,
        focus: np.ndarray,
        hide: Silhouette | None = None,
    ) -> None:
        """Blend the dashes as ``pose`` sees them into ``frame`` (in place).

        Args:
          frame: the image ``(H, W, 3)`` uint8.
          pose: the camera at this frame.
          focus: the point the camera looks at ``(2,)`` or ``(3,)`` (m, the robot): the
            dashes' width in pixels is taken at its distance.
          hide: the robot's silhouette.
        """
        if len(self._world) == 0:
            return
        near = np.abs(self._world[:, :2] - pose.position[:2]).max(axis=1) < MOVING_RANGE_M
        index = np.flatnonzero(near & self._usable)
        seen = np.zeros(len(self._world), dtype=bool)
        seen[index] = ~self._prisms.hide_prepared(pose.position, self._prepared, index)
        pixels, front = project(self._world, pose, self._view)
        front &= seen
        focal = 0.5 * self._view.height / math.tan(math.radians(pose.fovy_deg) / 2)
        target = np.array([focus[0], focus[1], TRAIL_HEIGHT_M])
        distance = float(np.linalg.norm(target - pose.position))
        half_width = float(np.clip(focal * PATH_DASH_HALF_WIDTH_M / max(distance, 1e-6), 0.6, 2.0))
        flat, alpha = self._coverage.polyline(pixels, front, half_width, self._view)
        if len(flat) == 0:
            return
        visible = outside_silhouette(flat, hide, self._coverage.width)
        blend(frame, flat[visible], alpha[visible], PATH_DASH_RGB, opacity=PATH_DASH_OPACITY)
