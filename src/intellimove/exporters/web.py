"""Images of a floor for a zoomable web map: the grid and the rooms as PNGs, downsampled.

A browser shows a floor as two image overlays laid over the map frame's extent (metres): the
occupancy grid (:func:`grid_png`: free white, occupied black, unknown grey) and the rooms filled
by their category's colour (:func:`rooms_png`, transparent outside rooms), both downsampled by one
integer factor (:func:`image_step`) so that the largest floor stays a few million pixels: one
image, never a DOM element per cell. Row 0 of an image is the top of the map (largest y), as in
a map_server image.
"""

from __future__ import annotations

import io
import math

import cv2
import numpy as np
from PIL import Image

from ..core.grid import OccupancyGrid
from ..core.semantic_map import SemanticMap
from .render import category_colours


def category_hex() -> dict[str, str]:
    """The fill colour of each room category (as in the rendered pictures), ``#rrggbb``."""
    return {c: "#" + "".join(f"{round(255 * v):02x}" for v in rgb) for c, rgb in category_colours().items()}

#: Most pixels an overlay image has; larger grids are downsampled by an integer step.
MAX_PIXELS = 4_000_000


def image_step(grid: OccupancyGrid, max_pixels: int = MAX_PIXELS) -> int:
    """Cells per image pixel along each axis: the smallest integer that fits ``max_pixels``."""
    return max(1, math.ceil(math.sqrt(grid.width * grid.height / max_pixels)))


def _png(array: np.ndarray) -> bytes:
    """A PNG of a uint8 (H, W) grey or (H, W, 4) RGBA array."""
    out = io.BytesIO()
    Image.fromarray(np.ascontiguousarray(array)).save(out, format="PNG", compress_level=6)
    return out.getvalue()


def grid_png(grid: OccupancyGrid, step: int) -> bytes:
    """The grid as a grey PNG, ``step`` cells a pixel (a pixel is occupied if any of its cells is)."""
    grey = np.full(grid.shape, 205, np.uint8)
    grey[grid.free] = 254
    grey[grid.occupied] = 40
    if step > 1:
        h, w = grid.shape
        pad = np.pad(grey, ((0, -h % step), (0, -w % step)), constant_values=205)
        grey = pad.reshape(pad.shape[0] // step, step, pad.shape[1] // step, step).min(axis=(1, 3))
    return _png(grey)


def rooms_png(smap: SemanticMap, step: int, *, alpha: int = 110) -> bytes:
    """The rooms filled with their category's colour (RGBA, transparent outside rooms)."""
    labels = smap.room_labels
    if step > 1:
        labels = cv2.resize(labels, (math.ceil(smap.grid.width / step), math.ceil(smap.grid.height / step)),
                            interpolation=cv2.INTER_NEAREST)
    colours = category_colours()
    lut = np.zeros((int(labels.max(initial=0)) + 1, 4), np.uint8)
    for r in smap.rooms.values():
        if r.id < len(lut):
            rgb = colours.get(r.category, (0.8, 0.8, 0.8))
            lut[r.id] = [round(255 * c) for c in rgb] + [alpha]
    return _png(lut[labels])
