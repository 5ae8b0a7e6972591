"""What is painted onto a rendered frame: polylines (the trail) and a caption.

Pure numpy on ``(H, W, 3)`` uint8 images; no GL.
"""

from __future__ import annotations

import numpy as np

TRAIL_WIDTH_PX = 3


def rasterize_polyline(
    pixels: np.ndarray, width: int, height: int, thickness: int = TRAIL_WIDTH_PX
) -> np.ndarray:
    """Flat pixel indices of a polyline ``(M, 2)`` (column, row) drawn ``thickness`` px wide."""
    if len(pixels) < 2:
        return np.empty(0, dtype=np.int64)
    starts, ends = pixels[:-1], pixels[1:]
    lengths = np.linalg.norm(ends - starts, axis=1)
    counts = np.maximum(2, np.ceil(lengths / 0.5).astype(np.int64) + 1)
    counts = np.minimum(counts, 4 * (width + height))  # a segment cut by the view: bounded
    owner = np.repeat(np.arange(len(starts)), counts)
    offsets = np.arange(counts.sum()) - np.repeat(np.cumsum(counts) - counts, counts)
    fraction = (offsets / np.repeat(counts - 1, counts))[:, None]
    samples = starts[owner] + fraction * (ends[owner] - starts[owner])
    radius = thickness // 2
    grid = np.arange(-radius, radius + 1)
    disk = np.array(
        [(dx, dy) for dx in grid for dy in grid if dx * dx + dy * dy <= radius * radius + 1]
    )
    cells = np.rint(samples).astype(np.int64)[:, None, :] + disk[None, :, :]
    cells = cells.reshape(-1, 2)
    inside = (
        (cells[:, 0] >= 0) & (cells[:, 0] < width) & (cells[:, 1] >= 0) & (cells[:, 1] < height)
    )
    cells = cells[inside]
    return np.unique(cells[:, 1] * width + cells[:, 0])


class CaptionPainter:
    """Draws one line of text in a dark box onto frames, from a cache of glyph masks.

    Each character is rasterised once (Pillow, FreeType); a frame then costs a few
    numpy blends on the caption's box instead of a full-image round trip through PIL.
    """

    def __init__(self, size: int) -> None:
        from PIL import ImageFont

        self._font = ImageFont.load_default(size=size)
        ascent, descent = self._font.getmetrics()
        self._height = ascent + descent
        self._glyphs: dict[str, tuple[np.ndarray, int]] = {}

    def _glyph(self, char: str) -> tuple[np.ndarray, int]:
        if char not in self._glyphs:
            from PIL import Image, ImageDraw

            advance = max(1, round(self._font.getlength(char)))
            image = Image.new("L", (advance + 2, self._height), 0)
            ImageDraw.Draw(image).text((0, 0), char, font=self._font, fill=255)
            self._glyphs[char] = (np.asarray(image, dtype=np.float32) / 255.0, advance)
        return self._glyphs[char]

    def draw(self, frame: np.ndarray, text: str, origin: tuple[int, int] = (4, 4)) -> None:
        """Paint ``text`` onto ``frame`` ``(H, W, 3)`` uint8 in place."""
        pad = 6
        glyphs = [self._glyph(c) for c in text]
        width = sum(advance for _, advance in glyphs) + 2 * pad + 2
        x0, y0 = origin
        x1 = min(frame.shape[1], x0 + width)
        y1 = min(frame.shape[0], y0 + self._height + 2 * pad)
        alpha = np.zeros((y1 - y0, width), dtype=np.float32)
        cursor = pad
        for mask, advance in glyphs:
            h, w = mask.shape
            piece = alpha[pad : pad + h, cursor : cursor + w]
            np.maximum(piece, mask[: piece.shape[0], : piece.shape[1]], out=piece)
            cursor += advance
        alpha = alpha[:, : x1 - x0, None]
        box = frame[y0:y1, x0:x1].astype(np.float32) * 0.42  # dark translucent box
        frame[y0:y1, x0:x1] = (box + (255.0 - box) * alpha).astype(np.uint8)
