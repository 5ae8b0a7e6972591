"""The trail of the controlled point: anti-aliased, composited under the robot.

The trail is a polyline on the floor. Its pixels are found in image space
(:class:`Coverage`: the exact coverage of a line of given width) and blended
into the rendered frame only where the depth buffer says the camera sees the
floor there (:func:`floor_thresholds`): the obstacles, anything taller than
``FLOOR_TOLERANCE_M`` hides the trail, as it would a painted line; and never
inside the robot's silhouette (the convex hull of its footprint cylinder, which
holds every part of it, casters included: :func:`outside_polygon`). For a fixed
camera (:class:`FixedTrail`) the coverage is accumulated as the run goes on, so a
frame only rasterises the last few segments; a moving camera
(:class:`MovingTrail`) re-projects the trail.

Both give the same picture whatever frame they start from: the trail is the
polyline through the logged positions at every ``TRAIL_STRIDE``-th step (an
absolute grid), and coverage is combined by ``max``, which is order-free.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass

import numpy as np

from patrolnav_mj.video.glview import View

TRAIL_RGB = np.array([25.0, 90.0, 215.0], dtype=np.float32)
"""Colour of the trail (RGB, 0-255)."""

TRAIL_OPACITY = 0.85
"""The trail lets the path's dots show through a little."""

TRAIL_HEIGHT_M = 0.012
"""Height of the trail above the floor (m): above the C-space discs and path markers."""

FLOOR_TOLERANCE_M = 0.01
"""A pixel shows the floor when what the camera sees there is at most this far above
the trail's height (m); the robot's chassis starts 4 cm up."""

TRAIL_STRIDE = 5
"""The trail's vertices are the logged positions at every ``TRAIL_STRIDE``-th step
(10 ms at MuJoCo's 2 ms step: at most 1.5 cm apart at the 1.5 m/s speed cap)."""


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
        self, pixels: np.ndarray, valid: np.ndarray, half_width: float, view: View
    ) -> tuple[np.ndarray, np.ndarray]:
        """Pixels covered by the polyline through ``pixels``.

        Args:
          pixels: vertices ``(M, 2)`` (column, row), continuous pixel coordinates.
          valid: ``(M,)`` which vertices may be used (in front of the camera); a segment
            needs both ends.
          half_width: half the line's width (pixels).
          view: the rectangle the line is clipped to.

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
        starts, delta = starts[keep], (ends - starts)[keep]
        sane = np.abs(delta).max(axis=1) < 2.0 * (view.width + view.height)
        starts, delta = starts[sane], delta[sane]  # a vertex next to the lens: dropped
        if len(starts) == 0:
            return empty
        horizontal = np.abs(delta[:, 0]) >= np.abs(delta[:, 1])
        parts = [
            self._scan(starts[horizontal], delta[horizontal], half_width, 0, view),
            self._scan(starts[~horizontal], delta[~horizontal], half_width, 1, view),
        ]
        flat = np.concatenate([p[0] for p in parts])
        alpha = np.concatenate([p[1] for p in parts])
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
        self, a: np.ndarray, d: np.ndarray, half_width: float, axis: int, view: View
    ) -> tuple[np.ndarray, np.ndarray]:
        """Segments ``a + s d`` (``s`` in [0, 1]) whose major axis is ``axis`` (0: x)."""
        if len(a) == 0:
            return np.empty(0, dtype=np.int64), np.empty(0, dtype=np.float32)
        other = 1 - axis
        length_sq = np.maximum((d**2).sum(axis=1), 1e-12)
        reach = half_width + 1.0
        begin = np.minimum(a[:, axis], a[:, axis] + d[:, axis])
        finish = np.maximum(a[:, axis], a[:, axis] + d[:, axis])
        low = np.floor(begin - reach).astype(np.int64)
        steps = np.ceil(finish + reach).astype(np.int64) - low + 1
        major = np.where(np.abs(d[:, axis]) > 1e-12, d[:, axis], 1.0)
        slope = np.where(np.abs(d[:, axis]) > 1e-12, d[:, other] / major, 0.0)
        extent = reach * np.sqrt(1.0 + slope**2) + 1.0  # half the pixels across a step
        span = np.ceil(2 * extent).astype(np.int64) + 1
        # one entry per step along the major axis
        owner = np.repeat(np.arange(len(a)), steps)
        line = low[owner] + np.arange(int(steps.sum())) - np.repeat(np.cumsum(steps) - steps, steps)
        along = np.clip(line + 0.5, begin[owner], finish[owner]) - a[owner, axis]
        middle = a[owner, other] + slope[owner] * along
        # one entry per pixel across each step
        counts = span[owner]
        cell = np.repeat(np.arange(len(line)), counts)
        offset = np.arange(int(counts.sum())) - np.repeat(np.cumsum(counts) - counts, counts)
        across = np.floor(middle - extent[owner]).astype(np.int64)[cell] + offset
        segment = owner[cell]
        point = np.empty((len(across), 2))
        point[:, axis] = line[cell] + 0.5
        point[:, other] = across + 0.5
        relative = point - a[segment]
        s = np.clip((relative * d[segment]).sum(axis=1) / length_sq[segment], 0.0, 1.0)
        gap = relative - s[:, None] * d[segment]
        alpha = np.clip(half_width + 0.5 - np.sqrt((gap**2).sum(axis=1)), 0.0, 1.0)
        column, row = (line[cell], across) if axis == 0 else (across, line[cell])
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


def convex_hull(points: np.ndarray) -> np.ndarray:
    """The convex hull ``(P, 2)`` of 2-D points ``(N, 2)``, counterclockwise (monotone chain)."""
    ordered = sorted({(float(x), float(y)) for x, y in points})
    if len(ordered) < 3:
        return np.array(ordered)

    def half(sequence: list[tuple[float, float]]) -> list[tuple[float, float]]:
        chain: list[tuple[float, float]] = []
        for point in sequence:
            while len(chain) >= 2:
                (ax, ay), (bx, by) = chain[-2], chain[-1]
                if (bx - ax) * (point[1] - ay) - (by - ay) * (point[0] - ax) > 0:
                    break
                chain.pop()
            chain.append(point)
        return chain

    lower, upper = half(ordered), half(ordered[::-1])
    return np.array(lower[:-1] + upper[:-1])


def outside_polygon(flat: np.ndarray, polygon: np.ndarray | None, image_width: int) -> np.ndarray:
    """Which pixels ``flat`` have their centre outside the convex ``polygon`` ``(P, 2)``.

    ``polygon`` counterclockwise in (column, row) coordinates as :func:`convex_hull` gives;
    ``None`` or a degenerate one hides nothing.
    """
    keep = np.ones(len(flat), dtype=bool)
    if polygon is None or len(polygon) < 3 or len(flat) == 0:
        return keep
    rows, columns = np.divmod(flat, image_width)
    x, y = columns + 0.5, rows + 0.5
    low, high = polygon.min(axis=0), polygon.max(axis=0)
    near = (x >= low[0]) & (x <= high[0]) & (y >= low[1]) & (y <= high[1])
    if not np.any(near):
        return keep
    inside = np.ones(int(near.sum()), dtype=bool)
    px, py = x[near], y[near]
    for (ax, ay), (bx, by) in zip(polygon, np.roll(polygon, -1, axis=0), strict=True):
        inside &= (bx - ax) * (py - ay) - (by - ay) * (px - ax) >= 0
    keep[np.flatnonzero(near)[inside]] = False
    return keep


def blend(
    frame: np.ndarray,
    flat: np.ndarray,
    alpha: np.ndarray,
    rgb: Sequence[float] | np.ndarray = TRAIL_RGB,
    opacity: float = 1.0,
) -> None:
    """Blend ``rgb`` into ``frame`` ``(H, W, 3)`` uint8 at pixels ``flat`` (in place).

    ``alpha`` ``(N,)`` is each pixel's coverage, scaled by ``opacity``.
    """
    if len(flat) == 0:
        return
    pixels = frame.reshape(-1, 3)
    a = (alpha * np.float32(opacity))[:, None]
    colour = np.asarray(rgb, dtype=np.float32)
    pixels[flat] = (pixels[flat] * (1.0 - a) + colour * a + 0.5).astype(np.uint8)


@dataclass
class CameraPose:
    """A camera as seen from the image: world position ``(3,)``, axes ``(3, 3)``, fovy (deg)."""

    position: np.ndarray
    rotation: np.ndarray
    fovy_deg: float


def trail_points(positions: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """The trail's vertices ``(G, 3)`` (m) and their logged steps ``(G,)``."""
    steps = np.arange(0, len(positions), TRAIL_STRIDE)
    world = np.column_stack([positions[steps], np.full(len(steps), TRAIL_HEIGHT_M)])
    return world, steps


def project(points: np.ndarray, pose: CameraPose, view: View) -> tuple[np.ndarray, np.ndarray]:
    """Pixel coordinates ``(N, 2)`` in the image of world points ``(N, 3)`` seen in ``view``.

    Returns the pixels and which points are in front of the camera (0.05 m or more).
    """
    local = (points - pose.position) @ pose.rotation
    depth = -local[:, 2]
    focal = 0.5 * view.height / math.tan(math.radians(pose.fovy_deg) / 2)
    safe = np.where(depth > 0.05, depth, 1.0)
    u = view.left + 0.5 * view.width + focal * local[:, 0] / safe
    v = view.top + 0.5 * view.height - focal * local[:, 1] / safe
    return np.stack([u, v], axis=1), depth > 0.05


class FixedTrail:
    """The trail seen by a camera that does not move: coverage accumulated frame by frame.

    Each pixel the trail covers keeps its coverage, where to read the depth buffer and
    the floor's limit there (:func:`floor_thresholds`), computed once: a frame costs a
    gather, a comparison and a blend over the trail's pixels.

    Args:
      positions: the controlled point at every logged step ``(K, 2)`` (m).
      pose: the camera.
      view: where it is drawn in the image.
      coverage: the rasteriser (and the image's size).
      half_width: half the trail's width (pixels).
      raw_depth: distance along the view axis (m) to depth-buffer value
        (:meth:`SceneRenderer.raw_depth`).
    """

    def __init__(
        self,
        positions: np.ndarray,
        pose: CameraPose,
        view: View,
        coverage: Coverage,
        half_width: float,
        raw_depth: Callable[[np.ndarray], np.ndarray],
    ) -> None:
        world, self._steps = trail_points(positions)
        self._pixels, self._front = project(world, pose, view)
        self._pose, self._view = pose, view
        self._coverage, self._half_width = coverage, half_width
        self._raw_depth = raw_depth
        self._reset()

    def _reset(self) -> None:
        size = self._coverage.width * self._coverage.height
        self._slot = np.full(size, -1, dtype=np.int64)  # pixel -> entry
        self._flat = np.empty(0, dtype=np.int64)
        self._values = np.empty(0, dtype=np.float32)
        self._depth_index = np.empty(0, dtype=np.int64)
        self._limit = np.empty(0, dtype=np.float32)
        self._upto = 0  # vertices [0, upto) are in the coverage

    def _extend(self, upto: int) -> None:
        start = max(0, self._upto - 1)
        flat, alpha = self._coverage.polyline(
            self._pixels[start:upto], self._front[start:upto], self._half_width, self._view
        )
        self._upto = upto
        slots = self._slot[flat]
        known = slots >= 0
        self._values[slots[known]] = np.maximum(self._values[slots[known]], alpha[known])
        fresh, alpha = flat[~known], alpha[~known]
        if len(fresh):
            self._slot[fresh] = np.arange(len(self._flat), len(self._flat) + len(fresh))
            index, limit = floor_thresholds(
                fresh,
                self._view,
                self._coverage.width,
                self._coverage.height,
                self._pose,
                self._raw_depth,
            )
            self._flat = np.concatenate([self._flat, fresh])
            self._values = np.concatenate([self._values, alpha])
            self._depth_index = np.concatenate([self._depth_index, index])
            self._limit = np.concatenate([self._limit, limit])

    def draw(
        self,
        frame: np.ndarray,
        depth: np.ndarray,
        step: int,
        hide: np.ndarray | None = None,
    ) -> None:
        """Blend the trail up to logged step ``step`` into ``frame`` where the floor shows.

        Args:
          frame: the image ``(H, W, 3)`` uint8 (in place).
          depth: its depth buffer ``(H, W)`` (bottom row first).
          step: the logged step shown.
          hide: a convex polygon ``(P, 2)`` (pixels) the trail stays out of: the robot.
        """
        upto = int(np.searchsorted(self._steps, step, side="right"))
        if upto < self._upto:
            self._reset()
        if upto > self._upto:
            self._extend(upto)
        if len(self._flat) == 0:
            return
        visible = depth.reshape(-1)[self._depth_index] <= self._limit
        flat, values = self._flat[visible], self._values[visible]
        keep = outside_polygon(flat, hide, self._coverage.width)
        blend(frame, flat[keep], values[keep], opacity=TRAIL_OPACITY)


class MovingTrail:
    """The trail seen by a camera that moves: re-projected at every frame.

    Args:
      positions: the controlled point at every logged step ``(K, 2)`` (m).
      view: where it is drawn in the image.
      coverage: the rasteriser (and the image's size).
      half_width_m: half the trail's width on the floor (m): it narrows with distance.
      raw_depth: distance along the view axis (m) to depth-buffer value.
    """

    def __init__(
        self,
        positions: np.ndarray,
        view: View,
        coverage: Coverage,
        half_width_m: float,
        raw_depth: Callable[[np.ndarray], np.ndarray],
    ) -> None:
        self._world, self._steps = trail_points(positions)
        self._view, self._coverage = view, coverage
        self._half_width_m = half_width_m
        self._raw_depth = raw_depth

    def draw(
        self,
        frame: np.ndarray,
        depth: np.ndarray,
        step: int,
        pose: CameraPose,
        hide: np.ndarray | None = None,
    ) -> None:
        """Blend the trail up to logged step ``step`` as ``pose`` sees it into ``frame``.

        Args:
          frame: the image ``(H, W, 3)`` uint8 (in place).
          depth: its depth buffer ``(H, W)`` (bottom row first).
          step: the logged step shown.
          pose: the camera, at this frame.
          hide: a convex polygon ``(P, 2)`` (pixels) the trail stays out of: the robot.
        """
        upto = int(np.searchsorted(self._steps, step, side="right"))
        if upto < 2:
            return
        pixels, front = project(self._world[:upto], pose, self._view)
        focal = 0.5 * self._view.height / math.tan(math.radians(pose.fovy_deg) / 2)
        distance = float(np.linalg.norm(self._world[upto - 1] - pose.position))
        half_width = float(np.clip(focal * self._half_width_m / max(distance, 1e-6), 1.0, 3.0))
        flat, alpha = self._coverage.polyline(pixels, front, half_width, self._view)
        if len(flat) == 0:
            return
        coverage = self._coverage
        index, limit = floor_thresholds(
            flat, self._view, coverage.width, coverage.height, pose, self._raw_depth
        )
        visible = (depth.reshape(-1)[index] <= limit) & outside_polygon(flat, hide, coverage.width)
        blend(frame, flat[visible], alpha[visible], opacity=TRAIL_OPACITY)
