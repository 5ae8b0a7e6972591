"""The trail's pixels: the exact coverage of a line of given width, and where the floor shows.

:class:`Coverage` finds, in image space, the pixels a polyline of given width
covers and by how much (anti-aliased); :func:`floor_thresholds` decides, from the
depth buffer of the scene drawn without the robot, where the camera sees the floor
(a painted line shows only there); :class:`CameraPose` is the camera they project
with. Used by :mod:`patrolnav_mj.video.trail`.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from patrolnav_mj.video.glview import View

TRAIL_RGB = np.array([25.0, 90.0, 215.0], dtype=np.float32)
"""Colour of the trail (RGB, 0-255)."""

TRAIL_HEIGHT_M = 0.012
"""Height of the trail above the floor (m): above the C-space discs and path markers."""

FLOOR_TOLERANCE_M = 0.01
"""A pixel shows the floor when what the camera sees there is at most this far above
the trail's height (m); the robot's chassis starts 4 cm up."""


@dataclass
class CameraPose:
    """A camera as seen from the image: world position ``(3,)``, axes ``(3, 3)``, fovy (deg)."""

    position: np.ndarray
    rotation: np.ndarray
    fovy_deg: float


class Coverage:
    """Anti-aliased coverage of thick polylines in an image, with reusable scratch buffers.

    A pixel's coverage is ``clip(half_width + 1/2 - d, 0, 1)`` with ``d`` the exact
    distance from its centre to the nearest segment (round joins and caps): the usual
    one-pixel box filter across a line's edge. Each segment is scanned along its
    major axis, one column (or row) of about ``2 (half_width + 1) / cos`` pixels per
    step, so the work is about the line's area; overlaps (joints) keep the largest
    coverage (``np.maximum.at``), without sorting.

    Args:
      width: the image's width (pixels).
      height: the image's height (pixels).
    """

    def __init__(self, width: int, height: int) -> None:
        self.width, self.height = width, height
        self._best = np.zeros(width * height, dtype=np.float32)
        self._owner = np.zeros(width * height, dtype=np.int64)

    def polyline(
        self,
        pixels: np.ndarray,
        valid: np.ndarray,
        half_width: float,
        view: View,
        *,
        joined: bool = False,
    ) -> tuple[np.ndarray, np.ndarray]:
        """Pixels covered by the polyline through ``pixels``.

        Args:
          pixels: vertices ``(M, 2)`` (column, row), continuous pixel coordinates.
          valid: ``(M,)`` which vertices may be used (in front of the camera); a segment
            needs both ends.
          half_width: half the line's width (pixels).
          view: the rectangle the line is clipped to.
          joined: the polyline turns gently (a trail's), so each segment is scanned only
            over its own extent along its major axis (plus a pixel), leaving its round
            caps to its neighbours, except at the two ends: about a third less work.
            The default scans every segment with its caps, whatever the batches
            (what incremental drawing needs to be batch-independent).

        Returns:
          Flat pixel indices ``(N,)`` int64 (unique, ``row * width + column``) and their
          coverage ``(N,)`` float32 in (0, 1].
        """
        empty = (np.empty(0, dtype=np.int64), np.empty(0, dtype=np.float32))
        if len(pixels) < 2:
            return empty
        starts, ends = pixels[:-1], pixels[1:]
        pad = half_width + 2.0
        low_x, high_x = view.left - pad, view.left + view.width + pad
        low_y, high_y = view.top - pad, view.top + view.height + pad
        keep = valid[:-1] & valid[1:]
        keep &= ~((starts[:, 0] < low_x) & (ends[:, 0] < low_x))
        keep &= ~((starts[:, 0] > high_x) & (ends[:, 0] > high_x))
        keep &= ~((starts[:, 1] < low_y) & (ends[:, 1] < low_y))
        keep &= ~((starts[:, 1] > high_y) & (ends[:, 1] > high_y))
        reach = np.full(len(starts), half_width + 1.0)
        if joined:
            interior = np.ones(len(starts), dtype=bool)
            interior[[0, -1]] = False
            interior[1:] &= keep[:-1]  # a neighbour on each side
            interior[:-1] &= keep[1:]
            reach[interior] = 1.0
        starts, delta, reach = starts[keep], (ends - starts)[keep], reach[keep]
        sane = np.abs(delta).max(axis=1) < 2.0 * (view.width + view.height)
        starts, delta, reach = starts[sane], delta[sane], reach[sane]  # next to the lens
        if len(starts) == 0:
            return empty
        flat, alpha = self._scan(starts, delta, half_width, reach, view)
        if len(flat) == 0:
            return empty
        best, owner = self._best, self._owner
        np.maximum.at(best, flat, alpha)
        order = np.arange(len(flat))
        owner[flat] = order
        unique = flat[owner[flat] == order]
        values = best[unique].copy()
        best[unique] = 0.0
        return unique, values

    def _scan(
        self,
        a: np.ndarray,
        d: np.ndarray,
        half_width: float,
        ends: np.ndarray,
        view: View,
    ) -> tuple[np.ndarray, np.ndarray]:
        """Coverage of the segments ``a + s d`` (``s`` in [0, 1]), ``a, d`` ``(S, 2)``.

        Each segment is scanned along its major axis, ``ends`` ``(S,)`` pixels beyond its
        two ends: its coordinates are swapped (``u`` along the major axis, ``v``
        across) for the scan and back at the end.
        """
        swapped = np.abs(d[:, 1]) > np.abs(d[:, 0])
        a = np.where(swapped[:, None], a[:, ::-1], a)
        d = np.where(swapped[:, None], d[:, ::-1], d)
        length_sq = np.maximum((d**2).sum(axis=1), 1e-12)
        reach = half_width + 1.0
        begin = np.minimum(a[:, 0], a[:, 0] + d[:, 0])
        finish = np.maximum(a[:, 0], a[:, 0] + d[:, 0])
        low = np.floor(begin - ends).astype(np.int64)
        steps = np.ceil(finish + ends).astype(np.int64) - low + 1
        flat_run = np.abs(d[:, 0]) > 1e-12
        slope = np.where(flat_run, d[:, 1] / np.where(flat_run, d[:, 0], 1.0), 0.0)
        extent = reach * np.sqrt(1.0 + slope**2) + 1.0  # half the pixels across a step
        span = np.ceil(2 * extent).astype(np.int64) + 1
        # one entry per step along the major axis
        owner = np.repeat(np.arange(len(a)), steps)
        line = low[owner] + np.arange(int(steps.sum())) - np.repeat(np.cumsum(steps) - steps, steps)
        along = np.clip(line + 0.5, begin[owner], finish[owner]) - a[owner, 0]
        start = np.floor(a[owner, 1] + slope[owner] * along - extent[owner]).astype(np.int64)
        # one entry per pixel across each step
        counts = span[owner]
        cell = np.repeat(np.arange(len(line)), counts)
        across = (
            start[cell]
            + np.arange(int(counts.sum()))
            - np.repeat(np.cumsum(counts) - counts, counts)
        )
        segment = owner[cell]
        u = line[cell] + 0.5 - a[segment, 0]
        v = across + 0.5 - a[segment, 1]
        du, dv = d[segment, 0], d[segment, 1]
        s = np.clip((u * du + v * dv) / length_sq[segment], 0.0, 1.0)
        alpha = np.clip(half_width + 0.5 - np.hypot(u - s * du, v - s * dv), 0.0, 1.0)
        flip = swapped[segment]
        column = np.where(flip, across, line[cell])
        row = np.where(flip, line[cell], across)
        inside = (alpha > 0) & view.contains(column, row)
        return row[inside] * self.width + column[inside], alpha[inside].astype(np.float32)


def pixel_rays(flat: np.ndarray, view: View, image_width: int, fovy_deg: float) -> np.ndarray:
    """Directions ``(N, 3)`` in the camera's axes of the pixels ``flat``, unit depth.

    The ray through a pixel's centre scaled so that its component along the view
    axis is 1: a point at linear depth ``z`` on it is ``z * ray``.
    """
    rows, columns = np.divmod(flat, image_width)
    focal = 0.5 * view.height / math.tan(math.radians(fovy_deg) / 2)
    x = (columns + 0.5 - view.left - 0.5 * view.width) / focal
    y = -(rows + 0.5 - view.top - 0.5 * view.height) / focal
    return np.stack([x, y, -np.ones_like(x)], axis=1)


def floor_thresholds(
    flat: np.ndarray,
    view: View,
    image_width: int,
    image_height: int,
    pose: CameraPose,
    raw_depth: Callable[[np.ndarray], np.ndarray],
) -> tuple[np.ndarray, np.ndarray]:
    """Where to read the depth buffer for pixels ``flat``, and the floor's limit there.

    The camera sees the floor (nothing higher than the trail) at a pixel when what it
    sees there is at least as far along the view axis as the point of its ray at the
    height ``TRAIL_HEIGHT_M + FLOOR_TOLERANCE_M``; in the depth buffer (reversed Z,
    nearer is larger) that is ``buffer <= limit``. A ray that never comes down to that
    height (looking up) never shows the floor.

    Returns:
      Flat indices ``(N,)`` into the depth buffer (bottom row first, as OpenGL stores
      it) and the limits ``(N,)`` float32.
    """
    rows, columns = np.divmod(flat, image_width)
    rays = pixel_rays(flat, view, image_width, pose.fovy_deg)
    down = rays @ pose.rotation[2]  # world height gained per metre of view depth
    drop = pose.position[2] - (TRAIL_HEIGHT_M + FLOOR_TOLERANCE_M)
    with np.errstate(divide="ignore", invalid="ignore"):
        distance = np.where(down < 0, drop / -down, np.inf)
    distance = np.where(distance > 0, distance, 0.0)  # a camera below it: everything
    limit = raw_depth(distance).astype(np.float32)
    limit[~(down < 0)] = -np.inf
    return (image_height - 1 - rows) * image_width + columns, limit
