"""Offscreen MuJoCo rendering of several views into one image, colour and depth together.

:class:`SceneRenderer` owns one GL context and one ``MjrContext``; each
:class:`View` is a camera drawn into a rectangle of the image (the overview
over the whole frame, the close-up inset into a corner), each with its own
``MjvScene``. ``mjr_render`` clears only its viewport, so the views are drawn
one after the other and the image (RGB) and the depth buffer are read back
once. The depth is what lets the trail be drawn under the robot
(:mod:`.trail`).
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from patrolnav_mj.mujoco.visual import apply_preset
from patrolnav_mj.video.gl import INSTALL_HINT, RenderError

MAX_GEOM = 20000
"""Geoms per view's ``MjvScene``."""


@dataclass(frozen=True)
class View:
    """One camera drawn into a rectangle of the image.

    Attributes:
      camera: the model's camera id.
      left, top, width, height: the rectangle in image pixels (top-left origin).
      hidden_groups: geom groups this view does not draw (a close view leaves out the
        path markers sized for the overview).
    """

    camera: int
    left: int
    top: int
    width: int
    height: int
    hidden_groups: tuple[int, ...] = ()

    @property
    def aspect(self) -> float:
        """Width / height of the rectangle (MuJoCo's frustum takes the viewport's)."""
        return self.width / self.height

    def contains(self, columns: np.ndarray, rows: np.ndarray) -> np.ndarray:
        """Which pixels ``(N,)`` (integer column, row) lie inside the rectangle."""
        return (
            (columns >= self.left)
            & (columns < self.left + self.width)
            & (rows >= self.top)
            & (rows < self.top + self.height)
        )


def disable_costly_flags(scene: Any) -> None:
    """Shadows, reflections and the skybox off (what costs most on llvmpipe)."""
    import mujoco

    for flag in (
        mujoco.mjtRndFlag.mjRND_SHADOW,
        mujoco.mjtRndFlag.mjRND_REFLECTION,
        mujoco.mjtRndFlag.mjRND_SKYBOX,
    ):
        scene.flags[flag] = 0


class SceneRenderer:
    """Draws views of a model's state into one ``(height, width, 3)`` image and its depth.

    Args:
      model: the ``MjModel`` (its offscreen buffer is grown to the image if needed and
        the preset's visual options are applied: pass a copy you may edit).
      width, height: the image (pixels).
      preset: ``"cpu"`` (no shadows, reflections, multisampling, skybox) or ``"default"``.
      views: how many views at most are drawn per image (one ``MjvScene`` each).
    """

    def __init__(
        self, model: Any, width: int, height: int, preset: str = "cpu", views: int = 2
    ) -> None:
        import mujoco

        self._mujoco = mujoco
        self.model = model
        self.width, self.height = width, height
        model.vis.global_.offwidth = max(model.vis.global_.offwidth, width)
        model.vis.global_.offheight = max(model.vis.global_.offheight, height)
        apply_preset(model, preset)
        self._context: Any = None
        self._mjr: Any = None
        try:
            self._context = mujoco.GLContext(width, height)
            self._context.make_current()
            self._mjr = mujoco.MjrContext(model, mujoco.mjtFontScale.mjFONTSCALE_150.value)
        except Exception as error:
            self.close()
            raise RenderError(
                f"cannot create an OpenGL context ({error}): {INSTALL_HINT}"
            ) from None
        mujoco.mjr_setBuffer(mujoco.mjtFramebuffer.mjFB_OFFSCREEN.value, self._mjr)
        self._mjr.readDepthMap = mujoco.mjtDepthMap.mjDEPTH_ZEROFAR
        self.scenes = [mujoco.MjvScene(model, maxgeom=MAX_GEOM) for _ in range(views)]
        if preset == "cpu":
            for scene in self.scenes:
                disable_costly_flags(scene)
        self.option = mujoco.MjvOption()
        self._camera = mujoco.MjvCamera()
        self._camera.type = mujoco.mjtCamera.mjCAMERA_FIXED
        self._rgb = np.empty((height, width, 3), dtype=np.uint8)
        self._depth = np.empty((height, width), dtype=np.float32)
        extent = float(model.stat.extent)
        self.znear = float(model.vis.map.znear) * extent
        self.zfar = float(model.vis.map.zfar) * extent

    def close(self) -> None:
        """Free the GL resources (idempotent)."""
        if self._mjr is not None:
            self._mjr.free()
            self._mjr = None
        if self._context is not None:
            self._context.free()
            self._context = None

    def render(
        self,
        data: Any,
        views: Sequence[View],
        *,
        depth: bool | Sequence[View] = True,
    ) -> tuple[np.ndarray, np.ndarray]:
        """Draw ``views`` of ``data`` (kinematics and cameras already computed).

        Args:
          data: the ``MjData`` to draw.
          views: the cameras and their rectangles, drawn in order.
          depth: read the depth buffer of the whole image (``True``), of none
            (``False``: the array returned is stale), or only of these views' rectangles.

        Returns:
          A fresh image ``(height, width, 3)`` uint8 (top row first) and the depth
          buffer ``(height, width)`` float32 *bottom row first*, as OpenGL stores it
          (reversed Z: 0 at the far plane; :meth:`linear_depth` converts). The depth
          array is reused by the next call.
        """
        mujoco = self._mujoco
        if self._mjr is None:
            raise RenderError("the renderer is closed")
        self._context.make_current()
        everything = mujoco.mjtCatBit.mjCAT_ALL.value
        for view, scene in zip(views, self.scenes, strict=False):
            self._camera.fixedcamid = view.camera
            shown = [int(self.option.geomgroup[group]) for group in view.hidden_groups]
            for group in view.hidden_groups:
                self.option.geomgroup[group] = 0
            mujoco.mjv_updateScene(
                self.model, data, self.option, None, self._camera, everything, scene
            )
            for group, flag in zip(view.hidden_groups, shown, strict=True):
                self.option.geomgroup[group] = flag
            mujoco.mjr_render(self._rect(view), scene, self._mjr)
        full = mujoco.MjrRect(0, 0, self.width, self.height)
        whole = depth is True
        mujoco.mjr_readPixels(self._rgb, self._depth if whole else None, full, self._mjr)
        if not isinstance(depth, bool):
            for view in depth:
                part = np.empty((view.height, view.width), dtype=np.float32)
                mujoco.mjr_readPixels(None, part, self._rect(view), self._mjr)
                bottom = self.height - view.top - view.height
                self._depth[bottom : bottom + view.height, view.left : view.left + view.width] = (
                    part
                )
        return self._rgb[::-1].copy(), self._depth

    def _rect(self, view: View) -> Any:
        """The OpenGL rectangle (bottom-left origin) of ``view``."""
        bottom = self.height - view.top - view.height
        return self._mujoco.MjrRect(view.left, bottom, view.width, view.height)

    def _coefficients(self) -> tuple[float, float]:
        far, near = np.float32(self.zfar), np.float32(self.znear)
        c_coef = -(far + near) / (far - near)
        d_coef = -(np.float32(2) * far * near) / (far - near)
        return float(np.float32(-0.5) * c_coef - np.float32(0.5)), float(np.float32(-0.5) * d_coef)

    def linear_depth(self, raw: np.ndarray) -> np.ndarray:
        """Distances along the view axis (m) of raw depth-buffer values (any shape).

        The inverse of MuJoCo's reversed-Z perspective projection with its near and far
        planes (``vis.map.znear/zfar`` times ``stat.extent``), as ``mujoco.Renderer`` does.
        """
        c_coef, d_coef = self._coefficients()
        return d_coef / (np.asarray(raw, dtype=np.float64) + c_coef)

    def raw_depth(self, distance: np.ndarray) -> np.ndarray:
        """The depth-buffer value ``(N,)`` of distances ``(N,)`` along the view axis (m).

        The inverse of :meth:`linear_depth`; nearer is larger (reversed Z), ``+inf``
        distance gives the far plane's value.
        """
        c_coef, d_coef = self._coefficients()
        with np.errstate(divide="ignore"):
            return d_coef / np.asarray(distance, dtype=np.float64) - c_coef
