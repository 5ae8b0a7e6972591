"""The robot's image in a view: where its parts project, its silhouette, its box, the ring.

:class:`RobotMarks` reads the robot's parts from the renderer's model once (the
chassis rim, the corners of every other part's box) and, per frame and view, where
they project (:meth:`RobotMarks.extent`): the convex hull that holds the robot's
image (:meth:`RobotMarks.outline`, never drawn over by the trail or a label), its
bounding box, and the ring that marks a small robot in the overview
(:meth:`RobotMarks.mark`). Used by :class:`patrolnav_mj.video.frames.FrameRenderer`.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from typing import Any

import numpy as np

from patrolnav_mj.mujoco import names
from patrolnav_mj.video.coverage import CameraPose, Coverage
from patrolnav_mj.video.glview import View
from patrolnav_mj.video.occlusion import Silhouette, blend
from patrolnav_mj.video.overlay import COLLISION_RGB
from patrolnav_mj.video.trail import project

ROBOT_TOP_M = 0.1
"""The chassis' top plate, nose and control-point marker are below this height above the
axle (m; the marker's top is at 0.082 m for the default robot)."""

RING_COLOURS = ((30, 30, 30), (255, 255, 255))
"""The marker ring: a dark outline under a white line."""

ALERT_RING_COLOURS = ((255, 255, 255), COLLISION_RGB)
"""The ring during a collision or an entry into a ``W_i``: red on a white outline."""

MARKED_BELOW_PX = 24.0
"""The overview rings the robot while its footprint is smaller than this (pixels)."""


class RobotMarks:
    """The robot in the renderer's copy of the model (module docstring).

    Args:
      mujoco: the ``mujoco`` module.
      model, data: the renderer's copy and its state (posed by the renderer).
      camera_pose: the pose of a camera id in the current state.
    """

    def __init__(
        self,
        mujoco: Any,
        model: Any,
        data: Any,
        camera_pose: Callable[[int], CameraPose],
    ) -> None:
        self._mujoco = mujoco
        self.model = model
        self.data = data
        self._camera_pose = camera_pose
        self._rings: dict[tuple[int, int, int], list[tuple[np.ndarray, np.ndarray]]] = {}
        self._outlines: dict[int, tuple[np.ndarray, np.ndarray]] = {}
        self._read_parts()

    def forget(self) -> None:
        """Drop the projections of the last frame (call once the state changed)."""
        self._outlines = {}

    def ring(self, gap: float, phase: tuple[int, int]) -> list[tuple[np.ndarray, np.ndarray]]:
        """The marker ring's two layers (offsets ``(N, 2)``, coverage ``(N,)``), cached.

        ``gap`` is its radius (pixels, in quarter pixels), ``phase`` the centre's
        sub-pixel position (quarter pixels).
        """
        key = (round(gap * 4), *phase)
        if key not in self._rings:
            size = 2 * math.ceil(gap + 4) + 1
            coverage = Coverage(size, size)
            view = View(0, 0, 0, size, size)
            centre = np.array([size // 2 + phase[0] / 4, size // 2 + phase[1] / 4])
            angles = np.linspace(0.0, 2 * math.pi, 33)
            circle = centre + key[0] / 4 * np.column_stack([np.cos(angles), np.sin(angles)])
            valid = np.ones(len(circle), dtype=bool)
            layers = []
            for half_width in (1.6, 0.7):
                flat, alpha = coverage.polyline(circle, valid, half_width, view)
                rows, columns = np.divmod(flat, size)
                offsets = np.column_stack([columns - size // 2, rows - size // 2])
                layers.append((offsets, alpha))
            self._rings[key] = layers
        return self._rings[key]

    def mark(self, frame: np.ndarray, view: View, *, alert: bool = False) -> None:
        """A ring around the robot where it is small, so the eye finds it at once.

        Drawn outside the robot's projected footprint: it never covers the robot.
        With ``alert`` (a collision, or the controlled point inside a ``W_i``) the ring
        is red and drawn whatever the robot's size.
        """
        pixels, front = self.extent(view)
        if not np.all(front):
            return
        centre = pixels[:16].mean(axis=0)  # the chassis rim's bottom
        across = float(np.max(np.ptp(pixels, axis=0)))
        if across > MARKED_BELOW_PX and not alert:
            return
        gap = across / 2 + max(3.0, 0.25 * across) + 2.0
        base = np.floor(centre).astype(int)
        phase = (int((centre[0] - base[0]) * 4), int((centre[1] - base[1]) * 4))
        height, width = frame.shape[:2]
        colours = ALERT_RING_COLOURS if alert else RING_COLOURS
        for (offsets, alpha), rgb in zip(self.ring(gap, phase), colours, strict=True):
            columns, rows = base[0] + offsets[:, 0], base[1] + offsets[:, 1]
            inside = (columns >= 0) & (columns < width) & (rows >= 0) & (rows < height)
            blend(frame, rows[inside] * width + columns[inside], alpha[inside], rgb)

    def _read_parts(self) -> None:
        """What :meth:`extent` projects, read from the model once.

        The chassis is a cylinder (its rim, a little wider, at its bottom and at
        ``ROBOT_TOP_M`` above the axle: the top plate, the nose and the control-point
        marker are below); every other geom of the robot (wheels, casters) by the
        corners of its bounding box in its own frame (``geom_aabb``).
        """
        mujoco, model = self._mujoco, self.model
        base = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_BODY, names.BASE_BODY)
        chassis = {
            mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_GEOM, n)
            for n in (names.CHASSIS_GEOM, names.CHASSIS_VISUAL)
        }
        self._base_body = base
        parts = [
            g
            for g in range(model.ngeom)
            if model.body_rootid[model.geom_bodyid[g]] == base and g not in chassis
        ]
        self._part_geoms = np.array(parts, dtype=np.int64)
        signs = np.array([[x, y, z] for x in (-1, 1) for y in (-1, 1) for z in (-1, 1)], float)
        aabb = model.geom_aabb[self._part_geoms]  # centre (3), half sizes (3), geom frame
        self._part_corners = aabb[:, None, :3] + signs[None, :, :] * aabb[:, None, 3:]
        geom = next(iter(chassis))
        radius = max(float(model.geom_size[g][0]) for g in chassis) * 1.03 + 0.003
        bottom = float(model.geom_pos[geom][2] - model.geom_size[geom][1])
        angles = np.linspace(0.0, 2 * math.pi, 16, endpoint=False)
        ring = radius * np.column_stack([np.cos(angles), np.sin(angles), np.zeros(16)])
        lift = np.array([[0.0, 0.0, bottom], [0.0, 0.0, ROBOT_TOP_M]])
        self._rim = np.vstack([ring + lift[0], ring + lift[1]])

    def extent(self, view: View) -> tuple[np.ndarray, np.ndarray]:
        """Pixels ``(N, 2)`` of points around every part of the robot, and which are in front.

        The chassis rim and the corners of the other parts' boxes (:meth:`_read_parts`)
        at the current state; their convex hull holds the robot's image. Computed once
        per frame and view.
        """
        key = view.camera * 100000 + view.left * 1000 + view.top
        if key not in self._outlines:
            data = self.data
            pose = self._camera_pose(view.camera)
            rotation = data.xmat[self._base_body].reshape(3, 3)
            rim = data.xpos[self._base_body] + self._rim @ rotation.T
            matrices = data.geom_xmat[self._part_geoms].reshape(-1, 3, 3)
            corners = self._part_corners @ matrices.transpose(0, 2, 1)
            corners += data.geom_xpos[self._part_geoms][:, None, :]
            points = np.vstack([rim, corners.reshape(-1, 3)])
            self._outlines[key] = project(points, pose, view)
        return self._outlines[key]

    def outline(self, view: View) -> Silhouette | None:
        """The robot's silhouette in ``view``: a convex region of the image holding it.

        ``None`` when part of the robot is behind the camera (then nothing is hidden).
        """
        pixels, front = self.extent(view)
        if not np.all(front):
            return None
        return Silhouette.of(pixels)

    def box(self, view: View) -> tuple[float, float, float, float] | None:
        """The robot's bounding box in ``view`` (left, top, right, bottom; pixels), 2 px wider."""
        pixels, front = self.extent(view)
        if not np.any(front):
            return None
        low, high = pixels[front].min(axis=0) - 2, pixels[front].max(axis=0) + 2
        return float(low[0]), float(low[1]), float(high[0]), float(high[1])
