"""The trail of the controlled point: anti-aliased, composited under the robot.

The trail is a polyline on the floor. Its pixels are found in image space
(:class:`Coverage`: the exact coverage of a line of given width) and blended
into the rendered frame only where the camera sees the floor: the obstacles hide
it, as they would a painted line, and it is never drawn inside the robot's
silhouette (a convex region around every part of the robot, casters included:
:class:`Silhouette`). For a fixed camera (:class:`FixedTrail`) the coverage is
accumulated as the run goes on and the obstacles' occlusion is decided once,
against the depth buffer of the scene drawn without the robot
(:func:`floor_thresholds`), so a frame only copies in precomputed colours; a
moving camera (:class:`MovingTrail`) re-projects a sparser trail and computes what
the obstacles hide (:class:`Prisms`: the only things on the floor besides the
robot), so no depth buffer is read at all.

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

MOVING_RANGE_M = 15.0
"""A moving camera draws the trail within this distance (m, along x and y): beyond,
it is a pixel thin at the horizon."""

CUT_PARTS = 8
"""Where an obstacle starts to hide a moving camera's trail, the segment is cut to an
eighth of its length (6 mm)."""

MOVING_STRIDE = 15
"""A moving camera's trail takes every 15th logged step (30 ms, at most 4.5 cm: 8 px
at a metre in the close-up), so a frame projects a few hundred vertices."""

EXTEND_EVERY = 8
"""A fixed camera's trail grows by 8 vertices (80 ms, at most 12 cm) at a time: its
newest part is under the robot's body (18 cm behind the controlled point) anyway."""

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


ALL = slice(None)
"""Every point (the default selection of :meth:`Prisms.hide_prepared`)."""


@dataclass(frozen=True)
class Prisms:
    """The physical obstacles as vertical elliptic prisms ``(x - c)' E (x - c) <= rho^2``.

    Attributes:
      centres: ``(n, 2)`` (m).
      matrices: ``E`` ``(n, 2, 2)``.
      rho: ``(n,)`` (m).
      height: the prisms' height (m); they stand on the floor.
    """

    centres: np.ndarray
    matrices: np.ndarray
    rho: np.ndarray
    height: float

    def hide(self, origin: np.ndarray, points: np.ndarray) -> np.ndarray:
        """Which of ``points`` ``(N, 3)`` (m) a prism hides from ``origin`` ``(3,)`` (m).

        The segment from ``origin`` to a point crosses prism ``i``'s ellipse for the
        ``t`` in ``[t1, t2]`` where a quadratic in ``t`` is negative; the segment's
        height falls along it, so it passes through the prism exactly when that
        interval meets ``[0, 1]`` and the height at ``min(t2, 1)`` is at most the
        prism's. Exact for the ellipse (the meshes are polygons inscribed in it).
        """
        return self.hide_prepared(origin, self.prepare(points))

    def prepare(self, points: np.ndarray) -> PreparedPoints:
        """The parts of :meth:`hide`'s quadratics that do not depend on the camera.

        With ``q = P - c_i`` and ``s = C - c_i`` (camera ``C``) the quadratic's
        coefficients are ``a = q'Eq - 2 (Eq).s + s'Es``, ``b = 2 (Eq).s - 2 s'Es``,
        ``c = s'Es - rho^2``: ``q'Eq`` and ``Eq`` are computed once per point.
        """
        points = np.asarray(points, dtype=float).reshape(-1, 3)
        relative = points[None, :, :2] - self.centres[:, None, :]  # (n, N, 2)
        turned = relative @ self.matrices.transpose(0, 2, 1)  # E q (E symmetric)
        return PreparedPoints(points, (turned * relative).sum(axis=2), turned)

    def hide_prepared(
        self, origin: np.ndarray, prepared: PreparedPoints, keep: slice | np.ndarray = ALL
    ) -> np.ndarray:
        """:meth:`hide` for prepared points (``keep``: which of them), from ``origin``."""
        points = prepared.points[keep]
        if len(self.rho) == 0 or len(points) == 0:
            return np.zeros(len(points), dtype=bool)
        s = origin[:2] - self.centres  # (n, 2)
        es = (self.matrices @ s[:, :, None])[:, :, 0]  # (n, 2)
        ses = (es * s).sum(axis=1)[:, None]  # (n, 1)
        cross = (prepared.turned[:, keep] @ s[:, :, None])[:, :, 0]  # (Eq).s, (n, N)
        a = prepared.quadratic[:, keep] - 2.0 * cross + ses
        b = 2.0 * cross - 2.0 * ses
        c = ses - (self.rho**2)[:, None]
        disc = b * b - 4.0 * a * c
        crosses = (disc >= 0) & (a > 1e-12)
        root = np.sqrt(np.where(crosses, disc, 0.0))
        safe = 2.0 * np.where(crosses, a, 1.0)
        t1, t2 = (-b - root) / safe, (-b + root) / safe
        z = origin[2] + np.clip(t2, 0.0, 1.0) * (points[:, 2] - origin[2])
        return np.any(crosses & (t2 >= 0) & (t1 <= 1) & (z <= self.height), axis=0)


@dataclass(frozen=True)
class PreparedPoints:
    """Points ``(N, 3)`` and, per prism, ``q'Eq`` ``(n, N)`` and ``Eq`` ``(n, N, 2)``."""

    points: np.ndarray
    quadratic: np.ndarray
    turned: np.ndarray


SILHOUETTE_DIRECTIONS = 16
"""Half-planes of a :class:`Silhouette` (its sides are within 2 % of the points' hull)."""


@dataclass(frozen=True)
class Silhouette:
    """A convex region of the image holding given points: the intersection of half-planes.

    ``normals`` ``(D, 2)`` are unit directions, ``support`` ``(D,)`` the largest
    ``normal . point`` over the points: a pixel is inside when ``normal . pixel <=
    support`` for every direction. With 16 directions the region exceeds the points'
    convex hull by at most 2 % of its size; it always contains it.
    """

    normals: np.ndarray
    support: np.ndarray

    @classmethod
    def of(cls, points: np.ndarray, directions: int = SILHOUETTE_DIRECTIONS) -> Silhouette:
        """The silhouette of points ``(N, 2)`` (pixels)."""
        angles = np.linspace(0.0, 2 * math.pi, directions, endpoint=False)
        normals = np.column_stack([np.cos(angles), np.sin(angles)])
        return cls(normals, (points @ normals.T).max(axis=0))

    def box(self) -> tuple[float, float, float, float]:
        """``(left, top, right, bottom)`` (pixels) around it (the axis directions)."""
        quarter = len(self.support) // 4
        right, bottom = self.support[0], self.support[quarter]
        left, top = -self.support[2 * quarter], -self.support[3 * quarter]
        return float(left), float(top), float(right), float(bottom)

    def outside(self, x: np.ndarray, y: np.ndarray) -> np.ndarray:
        """Which points ``(x, y)`` ``(N,)`` (pixels) are outside the region."""
        left, top, right, bottom = self.box()
        keep = (x < left) | (x > right) | (y < top) | (y > bottom)
        near = np.flatnonzero(~keep)
        if len(near):
            values = np.column_stack([x[near], y[near]]) @ self.normals.T
            keep[near] = np.any(values > self.support, axis=1)
        return keep


def outside_silhouette(
    flat: np.ndarray, silhouette: Silhouette | None, image_width: int
) -> np.ndarray:
    """Which pixels ``flat`` ``(N,)`` have their centre outside ``silhouette`` (``None``: all)."""
    if silhouette is None:
        return np.ones(len(flat), dtype=bool)
    rows, columns = np.divmod(flat, image_width)
    return silhouette.outside(columns + 0.5, rows + 0.5)


RGB = np.dtype((np.void, 3))
"""One pixel of an ``(H, W, 3)`` uint8 image as a single item: fancy indexing moves
whole pixels at once, about three times faster than rows of three bytes."""


def pixels_of(frame: np.ndarray) -> np.ndarray:
    """The pixels of ``frame`` ``(H, W, 3)`` uint8 as a flat ``(H W,)`` array of :data:`RGB`.

    A view: writing to it writes the frame.
    """
    return frame.reshape(-1, 3).view(RGB).reshape(-1)


def as_pixels(colours: np.ndarray) -> np.ndarray:
    """Colours ``(N, 3)`` uint8 as ``(N,)`` :data:`RGB` items (for :func:`pixels_of`)."""
    return np.ascontiguousarray(colours, dtype=np.uint8).view(RGB).reshape(-1)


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
    pixels = pixels_of(frame)
    under = pixels[flat].view(np.uint8).reshape(-1, 3)
    a = (alpha * np.float32(opacity))[:, None]
    colour = np.asarray(rgb, dtype=np.float32)
    pixels[flat] = as_pixels((under * (1.0 - a) + colour * a + 0.5).astype(np.uint8))


@dataclass
class CameraPose:
    """A camera as seen from the image: world position ``(3,)``, axes ``(3, 3)``, fovy (deg)."""

    position: np.ndarray
    rotation: np.ndarray
    fovy_deg: float


def trail_points(
    positions: np.ndarray, stride: int = TRAIL_STRIDE
) -> tuple[np.ndarray, np.ndarray]:
    """The trail's vertices ``(G, 3)`` (m) and their logged steps ``(G,)``: every ``stride``-th."""
    steps = np.arange(0, len(positions), stride)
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

    With a fixed camera only the robot moves, so what hides the trail is known in
    advance: the depth buffer of the scene *without the robot* (``static_depth``)
    decides once, when a pixel joins the trail, whether the floor shows there
    (:func:`floor_thresholds`); at each frame the pixels under the robot's
    silhouette are left out (:class:`Silhouette`). A frame costs one blend over
    the trail's pixels, no depth read.

    Args:
      positions: the controlled point at every logged step ``(K, 2)`` (m).
      pose: the camera.
      view: where it is drawn in the image.
      coverage: the rasteriser (and the image's size).
      half_width: half the trail's width (pixels).
      raw_depth: distance along the view axis (m) to depth-buffer value
        (:meth:`SceneRenderer.raw_depth`).
      static_depth: the depth buffer ``(H, W)`` (bottom row first) of the scene drawn
        without the robot.
      static_image: that scene's image ``(H, W, 3)`` uint8, or ``None``. With the CPU
        preset nothing but the robot changes a fixed camera's picture (no shadows, no
        reflections), so the blended colour of each trail pixel is computed once from
        it and a frame only copies those colours in; ``None`` blends at every frame.
      rgb: the trail's colour (default :data:`TRAIL_RGB`).
      shown: ``(K,)`` which logged steps the trail covers (default all): a segment is
        drawn where both its ends are shown (the red trail of a collision).
    """

    def __init__(
        self,
        positions: np.ndarray,
        pose: CameraPose,
        view: View,
        coverage: Coverage,
        half_width: float,
        raw_depth: Callable[[np.ndarray], np.ndarray],
        static_depth: np.ndarray,
        static_image: np.ndarray | None = None,
        *,
        rgb: Sequence[float] | np.ndarray = TRAIL_RGB,
        shown: np.ndarray | None = None,
    ) -> None:
        world, self._steps = trail_points(positions)
        self._pixels, self._front = project(world, pose, view)
        if shown is not None:
            self._front &= np.asarray(shown, dtype=bool)[self._steps]
        self._rgb = np.asarray(rgb, dtype=np.float32)
        self._pose, self._view = pose, view
        self._coverage, self._half_width = coverage, half_width
        self._raw_depth = raw_depth
        self._static = static_depth.reshape(-1).copy()
        self._background = (
            None if static_image is None else static_image.reshape(-1, 3).astype(np.float32)
        )
        self._reset()

    def _reset(self) -> None:
        size = self._coverage.width * self._coverage.height
        self._slot = np.full(size, -1, dtype=np.int64)  # pixel -> entry (-2: hidden)
        self._flat = np.empty(0, dtype=np.int64)
        self._values = np.empty(0, dtype=np.float32)
        self._x = np.empty(0, dtype=np.float64)
        self._y = np.empty(0, dtype=np.float64)
        self._colours = np.empty(0, dtype=RGB)
        self._upto = 0  # vertices [0, upto) are in the coverage

    def _extend(self, upto: int) -> None:
        start = max(0, self._upto - 1)
        flat, alpha = self._coverage.polyline(
            self._pixels[start:upto], self._front[start:upto], self._half_width, self._view
        )
        self._upto = upto
        slots = self._slot[flat]
        known = slots >= 0
        grown = slots[known][alpha[known] > self._values[slots[known]]]
        self._values[slots[known]] = np.maximum(self._values[slots[known]], alpha[known])
        if self._background is not None and len(grown):
            self._colours[grown] = self._mixed(self._flat[grown], self._values[grown])
        fresh, alpha = flat[slots == -1], alpha[slots == -1]
        if len(fresh) == 0:
            return
        width, height = self._coverage.width, self._coverage.height
        index, limit = floor_thresholds(
            fresh, self._view, width, height, self._pose, self._raw_depth
        )
        shows = self._static[index] <= limit
        self._slot[fresh[~shows]] = -2  # behind an obstacle for good
        fresh, alpha = fresh[shows], alpha[shows]
        self._slot[fresh] = np.arange(len(self._flat), len(self._flat) + len(fresh))
        rows, columns = np.divmod(fresh, width)
        self._flat = np.concatenate([self._flat, fresh])
        self._values = np.concatenate([self._values, alpha])
        self._x = np.concatenate([self._x, columns + 0.5])
        self._y = np.concatenate([self._y, rows + 0.5])
        if self._background is not None:
            self._colours = np.concatenate([self._colours, self._mixed(fresh, alpha)])

    def _mixed(self, flat: np.ndarray, alpha: np.ndarray) -> np.ndarray:
        """The trail blended over the static scene at pixels ``flat`` (``(N,)`` :data:`RGB`)."""
        assert self._background is not None
        a = (alpha * np.float32(TRAIL_OPACITY))[:, None]
        return as_pixels(
            (self._background[flat] * (1.0 - a) + self._rgb * a + 0.5).astype(np.uint8)
        )

    def _hidden(self, silhouette: Silhouette | None) -> np.ndarray:
        """Entries ``(M,)`` of the trail's pixels inside ``silhouette`` (the robot)."""
        if silhouette is None or len(self._flat) == 0:
            return np.empty(0, dtype=np.int64)
        width, height = self._coverage.width, self._coverage.height
        left, top, right, bottom = silhouette.box()
        x0, x1 = max(0, math.floor(left)), min(width, math.ceil(right) + 1)
        y0, y1 = max(0, math.floor(top)), min(height, math.ceil(bottom) + 1)
        if x1 <= x0 or y1 <= y0:
            return np.empty(0, dtype=np.int64)
        region = self._slot.reshape(height, width)[y0:y1, x0:x1]
        entries = region[region >= 0]
        if len(entries) == 0:
            return entries
        return entries[~silhouette.outside(self._x[entries], self._y[entries])]

    def draw(self, frame: np.ndarray, step: int, hide: Silhouette | None = None) -> None:
        """Blend the trail up to logged step ``step`` into ``frame`` where the floor shows.

        Args:
          frame: the image ``(H, W, 3)`` uint8 (in place).
          step: the logged step shown.
          hide: where the trail stays out of: the robot's silhouette.
        """
        upto = int(np.searchsorted(self._steps, step, side="right"))
        upto = max(min(upto, 1), upto // EXTEND_EVERY * EXTEND_EVERY)  # under the robot
        if upto < self._upto:
            self._reset()
        if upto > self._upto:
            self._extend(upto)
        if len(self._flat) == 0:
            return
        hidden = self._hidden(hide)
        flat = self._flat
        if len(hidden):
            keep = np.ones(len(flat), dtype=bool)
            keep[hidden] = False
        if self._background is not None:
            colours = self._colours
            if len(hidden):
                flat, colours = flat[keep], colours[keep]
            pixels_of(frame)[flat] = colours
            return
        values = self._values
        if len(hidden):
            flat, values = flat[keep], values[keep]
        blend(frame, flat, values, self._rgb, opacity=TRAIL_OPACITY)


class MovingTrail:
    """The trail seen by a camera that moves: re-projected at every frame.

    Args:
      positions: the controlled point at every logged step ``(K, 2)`` (m).
      view: where it is drawn in the image.
      coverage: the rasteriser (and the image's size).
      half_width_m: half the trail's width on the floor (m): it narrows with distance.
      prisms: the obstacles that may hide it (the only things besides the robot that
        stand on the floor): occlusion is computed, not read from the depth buffer.
      rgb: the trail's colour (default :data:`TRAIL_RGB`).
      shown: ``(K,)`` which logged steps the trail covers (default all).
    """

    def __init__(
        self,
        positions: np.ndarray,
        view: View,
        coverage: Coverage,
        half_width_m: float,
        prisms: Prisms,
        *,
        rgb: Sequence[float] | np.ndarray = TRAIL_RGB,
        shown: np.ndarray | None = None,
    ) -> None:
        self._world, self._steps = trail_points(positions, MOVING_STRIDE)
        self._rgb = np.asarray(rgb, dtype=np.float32)
        self._shown = None if shown is None else np.asarray(shown, dtype=bool)[self._steps]
        self._view, self._coverage = view, coverage
        self._half_width_m = half_width_m
        self._prisms = prisms
        self._prepared = prisms.prepare(self._world)
        self._range_m = MOVING_RANGE_M

    def draw(
        self,
        frame: np.ndarray,
        step: int,
        pose: CameraPose,
        hide: Silhouette | None = None,
    ) -> None:
        """Blend the trail up to logged step ``step`` as ``pose`` sees it into ``frame``.

        The vertices a prism hides from the camera (:meth:`Prisms.hide`) break the
        polyline; a segment with one end hidden is cut where its visible part ends
        (to ``1 / CUT_PARTS`` of its length); the robot's silhouette holds back the
        pixels under it.

        Args:
          frame: the image ``(H, W, 3)`` uint8 (in place).
          step: the logged step shown.
          pose: the camera, at this frame.
          hide: where the trail stays out of: the robot's silhouette.
        """
        upto = int(np.searchsorted(self._steps, step, side="right"))
        if upto < 2:
            return
        world = self._world[:upto]
        near = np.abs(world[:, :2] - pose.position[:2]).max(axis=1) < self._range_m
        seen = np.zeros(upto, dtype=bool)
        index = np.flatnonzero(near)
        seen[index] = ~self._prisms.hide_prepared(pose.position, self._prepared, index)
        if self._shown is not None:
            seen &= self._shown[:upto]
        world, seen = _cut_where_hidden(world, seen, near, self._prisms, pose.position)
        pixels, front = project(world, pose, self._view)
        front &= seen
        focal = 0.5 * self._view.height / math.tan(math.radians(pose.fovy_deg) / 2)
        distance = float(np.linalg.norm(self._world[upto - 1] - pose.position))
        half_width = float(np.clip(focal * self._half_width_m / max(distance, 1e-6), 1.0, 3.0))
        flat, alpha = self._coverage.polyline(pixels, front, half_width, self._view, joined=True)
        if len(flat) == 0:
            return
        visible = outside_silhouette(flat, hide, self._coverage.width)
        blend(frame, flat[visible], alpha[visible], self._rgb, opacity=TRAIL_OPACITY)


def _cut_where_hidden(
    world: np.ndarray,
    seen: np.ndarray,
    near: np.ndarray,
    prisms: Prisms,
    origin: np.ndarray,
) -> tuple[np.ndarray, np.ndarray]:
    """A polyline ``(M, 3)`` refined where a prism starts to hide it, and its visibility.

    ``CUT_PARTS - 1`` points are inserted in each segment (both ends ``near``) whose
    ends differ in being ``seen``; a point is visible when seen and near.
    """
    seen = seen & near
    changes = np.flatnonzero((seen[1:] != seen[:-1]) & near[1:] & near[:-1])
    if len(changes) == 0:
        return world, seen
    fractions = np.arange(1, CUT_PARTS) / CUT_PARTS
    inner = world[changes, None, :] + fractions[None, :, None] * (
        world[changes + 1, None, :] - world[changes, None, :]
    )
    inner = inner.reshape(-1, 3)
    inner_seen = ~prisms.hide(origin, inner)
    at = np.repeat(changes + 1, CUT_PARTS - 1)
    return np.insert(world, at, inner, axis=0), np.insert(seen, at, inner_seen)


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
