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

import numpy as np

from patrolnav_mj.video.coverage import (
    TRAIL_HEIGHT_M,
    TRAIL_RGB,
    CameraPose,
    Coverage,
    floor_thresholds,
)
from patrolnav_mj.video.glview import View
from patrolnav_mj.video.occlusion import (
    RGB,
    Prisms,
    Silhouette,
    as_pixels,
    blend,
    outside_silhouette,
    pixels_of,
)

TRAIL_OPACITY = 0.85
"""The trail lets the path's dots show through a little."""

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
