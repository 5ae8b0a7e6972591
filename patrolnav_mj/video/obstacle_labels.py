"""The obstacles' names on top of their prisms, where nothing stands in front of them.

:class:`ObstacleLabels` places each name at the top of its obstacle's prism and
draws it only where its box is in view with nothing in front (for the fixed
overview decided once on the depth of the scene without the robot, for a moving
camera at each frame from the prisms) and clear of the robot's box: a name never
covers the robot. Used by :class:`patrolnav_mj.video.frames.FrameRenderer`.
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np

from patrolnav_mj.video.coverage import CameraPose
from patrolnav_mj.video.glview import View
from patrolnav_mj.video.occlusion import RGB, Prisms, pixels_of
from patrolnav_mj.video.overlay import TEXT_DARK, TextPainter
from patrolnav_mj.video.recording import SceneSketch
from patrolnav_mj.video.robot_marks import RobotMarks
from patrolnav_mj.video.trail import project

LABEL_DEPTH_TOLERANCE_M = 0.3
"""A label's box may see things this much nearer than its anchor (the prism's own top)."""


class ObstacleLabels:
    """The labels of a scene's obstacles (module docstring).

    Args:
      sketch: the scene (names, centres, prisms).
      painter: the text painter of the labels.
      marks: the robot's image (a label never covers its box).
      linear_depth: the renderer's depth-buffer values to distances along the view (m).
    """

    def __init__(
        self,
        sketch: SceneSketch,
        painter: TextPainter,
        marks: RobotMarks,
        linear_depth: Callable[[np.ndarray], np.ndarray],
    ) -> None:
        self.sketch = sketch
        self._labels = painter
        self._marks = marks
        self._linear_depth = linear_depth
        self._static_labels: list[tuple[np.ndarray, np.ndarray]] | None = None

    def fix(self, image: np.ndarray, depth: np.ndarray, view: View, pose: CameraPose) -> None:
        """A fixed camera: decide once which labels show, and draw them once.

        ``image`` and ``depth``: the view drawn without the robot.
        """
        self._static_labels = self.layers(image, self.in_view(depth, view, pose), view, pose)

    def layers(
        self, image: np.ndarray, shown: np.ndarray, view: View, pose: CameraPose
    ) -> list[tuple[np.ndarray, np.ndarray]]:
        """Per obstacle, the pixels its label changes and their colours (:data:`RGB`).

        Drawn once on the scene without the robot: nothing else moves in a fixed
        camera's picture, so a frame copies them in (except a label the robot is under).
        An obstacle whose label does not show has no pixels.
        """
        left, top, _, _, _, _ = self.boxes(view, pose)
        layers = []
        for index, name in enumerate(self.sketch.names):
            if not shown[index]:
                layers.append((np.empty(0, dtype=np.int64), np.empty(0, dtype=RGB)))
                continue
            drawn = image.copy()
            self._labels.draw(drawn, name, int(left[index]), int(top[index]), TEXT_DARK,
                              halo=(255, 255, 255))  # fmt: skip
            changed = np.flatnonzero(np.any(drawn != image, axis=2).ravel())
            layers.append((changed, pixels_of(drawn)[changed]))
        return layers

    def boxes(self, view: View, pose: CameraPose) -> tuple[np.ndarray, ...]:
        """Per obstacle: its label's box (left, top, width), its anchor and its distance.

        Returns ``(left, top, width, anchor (n, 2), distance (n,), in front (n,))``.
        """
        from patrolnav_mj.mujoco.scene import OBSTACLE_HEIGHT

        sketch = self.sketch
        tops = np.column_stack([sketch.centres, np.full(len(sketch.names), OBSTACLE_HEIGHT)])
        pixels, front = project(tops, pose, view)
        distances = -((tops - pose.position) @ pose.rotation)[:, 2]
        widths = np.array([self._labels.width(name) for name in sketch.names])
        left = np.rint(pixels[:, 0] - widths / 2).astype(int)
        top = np.rint(pixels[:, 1] - self._labels.line_height / 2).astype(int)
        return left, top, widths, pixels, distances, front

    def in_view(self, depth: np.ndarray, view: View, pose: CameraPose) -> np.ndarray:
        """Which obstacles' labels ``(n,)`` fit in ``view`` with nothing in front of them.

        At the label's centre and at the four corners of its box, the depth buffer
        ``depth`` must see nothing nearer than the label's point (less
        ``LABEL_DEPTH_TOLERANCE_M``, the prism's own top).
        """
        names_count = len(self.sketch.names)
        shown = np.zeros(names_count, dtype=bool)
        if names_count == 0:
            return shown
        left, top, widths, anchor, distances, front = self.boxes(view, pose)
        lines = self._labels.line_height
        height = depth.shape[0]
        for index in range(names_count):
            right, bottom = left[index] + widths[index] - 1, top[index] + lines - 1
            columns = np.array(
                [round(float(anchor[index, 0])), left[index], right, left[index], right]
            )
            rows = np.array(
                [round(float(anchor[index, 1])), top[index], top[index], bottom, bottom]
            )
            if not front[index] or not np.all(view.contains(columns, rows)):
                continue
            seen = self._linear_depth(depth[height - 1 - rows, columns])
            shown[index] = bool(np.all(seen >= distances[index] - LABEL_DEPTH_TOLERANCE_M))
        return shown

    def unhidden(self, view: View, pose: CameraPose) -> np.ndarray:
        """Which labels ``(n,)`` a moving camera sees.

        In view, on a prism top it looks down on, and not behind another prism.
        """
        sketch = self.sketch
        prisms = sketch.prisms
        left, top, widths, _, _, front = self.boxes(view, pose)
        lines = self._labels.line_height
        inside = (
            front
            & (left >= view.left)
            & (left + widths <= view.left + view.width)
            & (top >= view.top)
            & (top + lines <= view.top + view.height)
            & (pose.position[2] > prisms.height)
        )
        for index in np.flatnonzero(inside):
            others = np.arange(len(sketch.names)) != index
            anchor = np.array([[*sketch.centres[index], prisms.height]])
            rest = Prisms(prisms.centres[others], prisms.matrices[others], prisms.rho[others],
                          prisms.height)  # fmt: skip
            inside[index] = not rest.hide(pose.position, anchor)[0]
        return inside

    def draw(self, frame: np.ndarray, view: View, pose: CameraPose) -> None:
        """The obstacles' names on top of their prisms, where nothing stands in front.

        A label needs its box in view with nothing in front of it (for the fixed
        overview decided once, on the depth of the scene without the robot:
        :meth:`in_view`; for a moving camera at each frame, from the prisms:
        :meth:`unhidden`) and its box clear of the robot's: a name never
        covers the robot.
        """
        sketch = self.sketch
        if not sketch.names:
            return
        left, top, widths, _, _, _ = self.boxes(view, pose)
        robot = self._marks.box(view)
        lines = self._labels.line_height
        if self._static_labels is not None:
            pixels = pixels_of(frame)
            for index, (flat, colours) in enumerate(self._static_labels):
                x0, y0 = int(left[index]), int(top[index])
                if len(flat) and (
                    robot is None
                    or robot[0] > x0 + widths[index]
                    or robot[2] < x0
                    or robot[1] > y0 + lines
                    or robot[3] < y0
                ):
                    pixels[flat] = colours
            return
        shown = self.unhidden(view, pose)
        for index in (int(k) for k in np.flatnonzero(shown)):
            x0, y0 = int(left[index]), int(top[index])
            if robot is not None and not (
                x0 + widths[index] < robot[0]
                or x0 > robot[2]
                or y0 + lines < robot[1]
                or y0 > robot[3]
            ):
                continue  # never over the robot
            name = sketch.names[index]
            self._labels.draw(frame, name, x0, y0, TEXT_DARK, halo=(255, 255, 255), cache=True)
