"""What is drawn onto a rendered frame besides the trail: caption, legend, labels, inset frame.

Pure numpy on ``(H, W, 3)`` uint8 images, glyphs rasterised once by Pillow (FreeType).
The caption bar (top) and the legend strip (bottom) are opaque: the framing keeps
the scene's content out of them (:mod:`.framing`), so they hide nothing, and a
frame costs a copy of a prepared strip plus the caption's changing text.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

BAR_RGB = (32, 36, 44)
"""Background of the caption bar."""

LEGEND_RGB = (245, 246, 248)
"""Background of the legend strip."""

TEXT_LIGHT = (250, 250, 250)
WORDS_RGB = (255, 214, 102)
"""The caption's description of what the controller does."""
TEXT_DARK = (28, 30, 36)
ALERT_RGB = (255, 92, 80)
"""The caption's words while the robot touches an obstacle or is inside a ``W_i``."""
COLLISION_RGB = (220, 30, 30)
"""The trail, the marker ring and the view's border during a collision or an entry."""

# what the scene looks like (models/scene.xml, patrolnav_mj.mujoco.scene, CPU preset)
PATH_RGB = (26, 26, 26)
CSPACE_RGB = (240, 238, 128)
"""The translucent C-space disc over the floor, as rendered."""
OBSTACLE_RGB = (252, 172, 132)
ROBOT_RGB = (41, 97, 181)
ROBOT_TOP_RGB = (230, 230, 235)
NOSE_RGB = (242, 191, 26)
INSET_BORDER_RGB = (250, 250, 250)


def font_size_for(height: int) -> int:
    """Caption and legend font size (pixels) for a frame ``height`` pixels high."""
    return max(9, min(22, round(height / 34)))


class TextPainter:
    """Draws text onto frames from a cache of glyph masks (one Pillow font, one size)."""

    def __init__(self, size: int) -> None:
        from PIL import ImageFont

        self.size = size
        font = ImageFont.load_default(size=size)
        if not isinstance(font, ImageFont.FreeTypeFont):  # Pillow without FreeType
            raise RuntimeError("Pillow without FreeType cannot draw the captions")
        self._font = font
        ascent, descent = self._font.getmetrics()
        self.line_height = ascent + descent
        self._glyphs: dict[str, tuple[np.ndarray, int]] = {}
        self._sprites: dict[tuple[str, bool], tuple[np.ndarray, np.ndarray | None]] = {}

    def _glyph(self, char: str) -> tuple[np.ndarray, int]:
        if char not in self._glyphs:
            from PIL import Image, ImageDraw

            advance = max(1, round(self._font.getlength(char)))
            image = Image.new("L", (advance + 2, self.line_height), 0)
            ImageDraw.Draw(image).text((0, 0), char, font=self._font, fill=255)
            self._glyphs[char] = (np.asarray(image, dtype=np.float32) / 255.0, advance)
        return self._glyphs[char]

    def width(self, text: str) -> int:
        """Width of ``text`` in pixels."""
        return sum(self._glyph(c)[1] for c in text) + 2

    def mask(self, text: str) -> np.ndarray:
        """Coverage ``(line_height, width)`` float32 in [0, 1] of ``text``."""
        glyphs = [self._glyph(c) for c in text]
        alpha = np.zeros((self.line_height, self.width(text)), dtype=np.float32)
        cursor = 0
        for mask, advance in glyphs:
            piece = alpha[:, cursor : cursor + mask.shape[1]]
            np.maximum(piece, mask[:, : piece.shape[1]], out=piece)
            cursor += advance
        return alpha

    def draw(
        self,
        frame: np.ndarray,
        text: str,
        left: int,
        top: int,
        rgb: Sequence[int],
        *,
        halo: Sequence[int] | None = None,
        cache: bool = False,
    ) -> None:
        """Paint ``text`` with its top-left corner at ``(left, top)`` (in place, clipped).

        ``halo``: a one-pixel outline of this colour first (labels over the scene).
        ``cache``: keep the text's masks for the next call (labels that come back).
        """
        key = (text, halo is not None)
        masks = self._sprites.get(key) if cache else None
        if masks is None:
            alpha = self.mask(text)
            outline = None
            if halo is not None:
                outline = alpha.copy()
                for dy, dx in ((-1, 0), (1, 0), (0, -1), (0, 1)):
                    np.maximum(outline, np.roll(alpha, (dy, dx), axis=(0, 1)), out=outline)
            masks = (alpha, outline)
            if cache:
                self._sprites[key] = masks
        alpha, outline = masks
        if outline is not None and halo is not None:
            paint(frame, outline, left, top, halo)
        paint(frame, alpha, left, top, rgb)


def paint(frame: np.ndarray, alpha: np.ndarray, left: int, top: int, rgb: Sequence[int]) -> None:
    """Blend colour ``rgb`` with coverage ``alpha`` ``(h, w)`` at ``(left, top)`` (clipped)."""
    height, width = frame.shape[:2]
    x0, y0 = max(0, left), max(0, top)
    x1, y1 = min(width, left + alpha.shape[1]), min(height, top + alpha.shape[0])
    if x1 <= x0 or y1 <= y0:
        return
    a = alpha[y0 - top : y1 - top, x0 - left : x1 - left, None]
    region = frame[y0:y1, x0:x1].astype(np.float32)
    colour = np.asarray(rgb, dtype=np.float32)
    frame[y0:y1, x0:x1] = (region + (colour - region) * a + 0.5).astype(np.uint8)


@dataclass(frozen=True)
class Strip:
    """A prepared opaque strip: its image ``(h, W, 3)`` and its top row in the frame."""

    image: np.ndarray
    top: int

    def draw(self, frame: np.ndarray) -> None:
        """Copy the strip into ``frame`` (in place; clipped to the frame)."""
        top = max(0, self.top)
        rows = min(frame.shape[0] - top, self.image.shape[0] - (top - self.top))
        if rows > 0:
            frame[top : top + rows] = self.image[top - self.top : top - self.top + rows]


class CaptionBar:
    """The top bar: scenario, time, speed, and what the controller does, in words.

    Args:
      width: frame width (pixels).
      size: font size (pixels).
    """

    def __init__(self, width: int, size: int) -> None:
        self.text = TextPainter(size)
        self.pad = max(3, size // 3)
        self.height = self.text.line_height + 2 * self.pad
        self._blank = np.empty((self.height, width, 3), dtype=np.uint8)
        self._blank[:] = BAR_RGB
        self.width = width
        self._tiles: dict[tuple[str, tuple[int, ...]], tuple[np.ndarray, int]] = {}

    def fits(self, texts: Sequence[str]) -> bool:
        """Whether every one of ``texts`` fits on the bar."""
        return all(self.text.width(t) + 2 * self.pad <= self.width for t in texts)

    def _tile(self, text: str, rgb: tuple[int, ...]) -> tuple[np.ndarray, int]:
        """``text`` in ``rgb`` on the bar's colour ``(line_height, w, 3)`` uint8, its advance."""
        key = (text, rgb)
        if key not in self._tiles:
            alpha = self.text.mask(text)[:, :, None]
            background = np.asarray(BAR_RGB, dtype=np.float32)
            tile = background + (np.asarray(rgb, dtype=np.float32) - background) * alpha
            advance = self.text.width(text) - 2
            self._tiles[key] = ((tile + 0.5).astype(np.uint8), advance)
        return self._tiles[key]

    def _write(
        self, bar: np.ndarray, text: str, left: int, rgb: tuple[int, ...], *, whole: bool
    ) -> None:
        """Compose ``text`` onto ``bar`` from cached tiles, one per character or whole.

        The text is lighter than the bar in every channel, so overlapping glyph edges
        combine by ``max``, as their coverage would.
        """
        pieces = [text] if whole else list(text)
        cursor = left
        for piece in pieces:
            tile, advance = self._tile(piece, rgb)
            width = min(tile.shape[1], self.width - cursor)
            if width > 0:
                region = bar[self.pad : self.pad + tile.shape[0], cursor : cursor + width]
                np.maximum(region, tile[: region.shape[0], :width], out=region)
            cursor += advance

    def draw(
        self,
        frame: np.ndarray,
        left_text: str,
        right_text: str,
        right_rgb: tuple[int, ...] = WORDS_RGB,
    ) -> None:
        """The bar with ``left_text`` at the left and ``right_text`` flush right."""
        bar = frame[: self.height]
        bar[:] = self._blank[: bar.shape[0]]
        self._write(bar, left_text, self.pad, TEXT_LIGHT, whole=False)
        right = self.width - self.pad - self.text.width(right_text)
        self._write(bar, right_text, right, right_rgb, whole=True)


LEGEND_ITEMS = ("path", "C-space W_i", "obstacle", "trail", "collision", "robot", "grid 1 m")
"""Every legend entry, in order (each with its swatch); a video lists those it shows."""


def _swatch(kind: str, size: int) -> np.ndarray:
    """An RGB swatch ``(size, 2 size, 3)`` on the legend's background."""
    from PIL import Image, ImageDraw

    scale = 4  # drawn large, then reduced: anti-aliased edges
    w, h = 2 * size * scale, size * scale
    image = Image.new("RGB", (w, h), LEGEND_RGB)
    draw = ImageDraw.Draw(image)
    mid = h // 2
    if kind == "path":
        for k in range(4):
            x = (k + 0.5) * w / 4
            r = h * 0.09
            draw.rectangle([x - r, mid - r, x + r, mid + r], fill=PATH_RGB)
    elif kind == "C-space W_i":
        draw.ellipse([w * 0.05, h * 0.12, w * 0.95, h * 0.88], fill=CSPACE_RGB)
    elif kind == "obstacle":
        draw.ellipse([w * 0.05, h * 0.12, w * 0.95, h * 0.88], fill=CSPACE_RGB)
        draw.ellipse([w * 0.25, h * 0.3, w * 0.75, h * 0.7], fill=OBSTACLE_RGB)
    elif kind == "trail":
        draw.line([(w * 0.05, mid + h * 0.15), (w * 0.95, mid - h * 0.15)], fill=(25, 90, 215),
                  width=max(2, h // 6))  # fmt: skip
    elif kind == "collision":  # the red stretch of the trail and the red ring
        draw.line([(w * 0.05, mid + h * 0.15), (w * 0.6, mid - h * 0.02)], fill=COLLISION_RGB,
                  width=max(2, h // 6))  # fmt: skip
        r = h * 0.3
        draw.ellipse([w * 0.72 - r, mid - r, w * 0.72 + r, mid + r], outline=COLLISION_RGB,
                     width=max(2, h // 8))  # fmt: skip
    elif kind == "robot":
        r = h * 0.42
        cx = w / 2
        draw.ellipse([cx - r, mid - r, cx + r, mid + r], fill=ROBOT_RGB)
        r2 = r * 0.8
        draw.ellipse([cx - r2, mid - r2, cx + r2, mid + r2], fill=ROBOT_TOP_RGB)
        draw.rectangle([cx + r * 0.35, mid - r * 0.14, cx + r * 0.8, mid + r * 0.14], fill=NOSE_RGB)
    elif kind == "grid 1 m":
        light, dark = (229, 232, 237), (218, 221, 229)
        cell = h // 2
        for i in range(0, w, cell):
            for j in range(0, h, cell):
                colour = light if ((i // cell) + (j // cell)) % 2 == 0 else dark
                draw.rectangle([i, j, i + cell - 1, j + cell - 1], fill=colour)
    reduced = image.resize((2 * size, size), Image.Resampling.LANCZOS)
    return np.asarray(reduced, dtype=np.uint8)


def legend_strip(width: int, size: int, items: Sequence[str] = LEGEND_ITEMS) -> np.ndarray:
    """The legend: swatches and names of what the video shows, ``(h, width, 3)`` uint8.

    Args:
      width: the frame's width (pixels); the entries flow into as many rows as it needs.
      size: the font size (pixels).
      items: the entries, from :data:`LEGEND_ITEMS` (what this video shows).
    """
    unknown = [item for item in items if item not in LEGEND_ITEMS]
    if unknown:
        raise ValueError(f"no legend entry {unknown[0]!r} (choose from {LEGEND_ITEMS})")
    text = TextPainter(size)
    pad = max(3, size // 3)
    swatch = text.line_height
    entries = []
    for item in items:
        entries.append((item, 2 * swatch + pad // 2 + text.width(item)))
    rows: list[list[tuple[str, int]]] = [[]]
    used = pad
    for item, extent in entries:
        if rows[-1] and used + extent + 2 * pad > width:
            rows.append([])
            used = pad
        rows[-1].append((item, extent))
        used += extent + 2 * pad
    row_height = text.line_height + pad
    strip = np.empty((len(rows) * row_height + pad, width, 3), dtype=np.uint8)
    strip[:] = LEGEND_RGB
    strip[0, :] = (200, 203, 210)  # a hairline above the legend
    for index, row in enumerate(rows):
        top = pad + index * row_height
        total = sum(extent for _, extent in row) + 2 * pad * (len(row) - 1)
        cursor = max(pad, (width - total) // 2)
        for item, extent in row:
            image = _swatch(item, swatch)
            right = min(width, cursor + image.shape[1])
            strip[top : top + swatch, cursor:right] = image[:, : right - cursor]
            text.draw(strip, item, cursor + image.shape[1] + pad // 2, top, TEXT_DARK)
            cursor += extent + 2 * pad
    return strip


def frame_box(
    frame: np.ndarray,
    left: int,
    top: int,
    width: int,
    height: int,
    rgb: Sequence[int] = INSET_BORDER_RGB,
    thickness: int = 2,
) -> None:
    """A border ``thickness`` pixels wide just outside the rectangle (in place, clipped)."""
    rows, columns = frame.shape[:2]
    x0, x1 = max(0, left - thickness), min(columns, left + width + thickness)
    y0, y1 = max(0, top - thickness), min(rows, top + height + thickness)
    frame[y0 : min(rows, max(0, top)), x0:x1] = rgb
    frame[max(0, top + height) : y1, x0:x1] = rgb
    frame[y0:y1, x0 : min(columns, max(0, left))] = rgb
    frame[y0:y1, max(0, left + width) : x1] = rgb
