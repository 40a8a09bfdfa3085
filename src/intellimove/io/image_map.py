"""Plain map images (no YAML): greys read as free, unknown and occupied cells.

:func:`load_image_map` reads them with explicit levels (the room-segmentation benchmark's
convention by default): grey >= ``free_threshold`` (250) free, every other pixel an obstacle,
and with ``unknown_tolerance`` the image's most common non-free grey (the background of a SLAM
map's render) and the greys within that many levels of it unknown. :func:`read_image_map` finds
the levels in the image itself (:func:`image_levels`: ``map_saver``'s 205 or a render's dominant
background grey as unknown, free from 231 up), which is what
``intellimove segment map.png`` does without flags. Grey is ITU-R 601 luma. Images must be grey-valued: an RGB
image in which some pixel's channels differ is rejected, as is an image with transparent
pixels or one larger than :data:`~intellimove.core.grid.MAX_CELLS` (checked from the header).
"""

from __future__ import annotations

import math
import os
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from PIL import Image

from ..core.errors import MapFormatError, MapValueError, brief
from ..core.grid import FREE, OCCUPIED, UNKNOWN, OccupancyGrid
from .imagefile import IMAGE_ERRORS, open_image


def read_grey_image(path: str | os.PathLike) -> np.ndarray:
    """The grey values (uint8, ``(row, col)``, row 0 = top) of a grey-valued image file."""
    path = Path(path)
    if not path.is_file():
        raise MapFormatError(f"{path}: image file does not exist")
    img: Image.Image  # the file's image, then the converted one
    try:
        with open_image(path) as img:
            img.load()
            mode = img.mode
            if mode == "P":
                img = img.convert("RGBA")
                mode = "RGBA"
            if mode in ("I;16", "I;16B", "I;16L", "I"):
                raise MapFormatError(f"{path}: {mode} image; expected an 8-bit grey map image")
            if mode not in ("1", "L", "LA", "RGB", "RGBA"):
                raise MapFormatError(f"{path}: unsupported image mode {brief(mode)} (expected grey)")
            arr = np.asarray(img.convert("RGBA") if mode != "L" else img)
    except IMAGE_ERRORS as err:
        raise MapFormatError(f"{path}: not a readable image ({err})") from err
    if arr.ndim == 2:
        return arr.astype(np.uint8)
    rgb, alpha = arr[..., :3], arr[..., 3]
    if (alpha < 255).any():
        raise MapFormatError(f"{path}: has transparent pixels; expected an opaque grey map image")
    if not ((rgb[..., 0] == rgb[..., 1]).all() and (rgb[..., 1] == rgb[..., 2]).all()):
        raise MapFormatError(f"{path}: is a colour image; expected a grey map image (R = G = B in every pixel)")
    return rgb[..., 0].copy()


@dataclass(frozen=True)
class ImageLevels:
    """How a map image's greys are read: ``free_threshold`` and above free; ``unknown`` and the
    greys within ``tolerance`` of it unknown (``None``: no unknown class); the rest occupied."""

    free_threshold: int
    unknown: int | None = None
    tolerance: int = 3

    def describe(self) -> str:
        unknown = f", {self.unknown} +- {self.tolerance} unknown" if self.unknown is not None else ", no unknown grey"
        return f"grey >= {self.free_threshold} free{unknown}, the rest occupied"


#: The share of an image's pixels its unknown grey must hold for :func:`image_levels` to see one.
BACKGROUND_SHARE = 0.10
#: Greys :func:`image_levels` considers as the unknown (background) level.
BACKGROUND_LEVELS = range(100, 240)
#: Free from this grey up (90 % of white) when the unknown grey is darker: a rendered map's
#: blurred greys between unknown and free are not free, as the raw-map benchmark's ground truth
#: was drawn (``map_saver``'s own files hold no grey between 205 and 254).
FREE_FROM = 231


def image_levels(grey: np.ndarray, *, tolerance: int = 3) -> ImageLevels:
    """The levels of a map image (uint8 greys) read from its histogram: the unknown grey U is
    the most common of :data:`BACKGROUND_LEVELS` when it holds at least :data:`BACKGROUND_SHARE`
    of the pixels (``map_saver``'s 205, the background of a rendered SLAM map: 205, 230, 153 in
    the raw-map benchmark) and U +- ``tolerance`` is unknown; free is :data:`FREE_FROM` and up,
    or above U when U is lighter. Without U (a drawing: free, walls, perhaps a dark outside),
    250 and up is free, as :func:`load_image_map` reads by default. Everything else is an
    obstacle."""
    hist = np.bincount(grey.ravel(), minlength=256)
    background = hist[BACKGROUND_LEVELS.start:BACKGROUND_LEVELS.stop]
    if background.max() < BACKGROUND_SHARE * grey.size:
        return ImageLevels(250, None, tolerance)
    unknown = BACKGROUND_LEVELS.start + int(np.argmax(background))
    return ImageLevels(max(FREE_FROM, unknown + 1), unknown, tolerance)


def _check_resolution(resolution: float) -> None:
    if isinstance(resolution, bool) or not isinstance(resolution, int | float) or not (
            math.isfinite(resolution) and resolution > 0):
        raise MapValueError(f"resolution must be a finite number > 0 (metres/pixel), got {brief(resolution)}")


def grid_from_grey(grey: np.ndarray, resolution: float, levels: ImageLevels,
                   origin: tuple[float, float, float] = (0.0, 0.0, 0.0)) -> OccupancyGrid:
    """An occupancy grid (free 0, occupied 100, unknown -1) from an image's greys read by
    ``levels``; ``resolution`` is metres per pixel, row 0 the top of the image."""
    _check_resolution(resolution)
    free = grey >= levels.free_threshold
    data = np.where(free, FREE, OCCUPIED).astype(np.int8)
    if levels.unknown is not None:
        data[~free & (np.abs(grey.astype(np.int16) - levels.unknown) <= levels.tolerance)] = UNKNOWN
    return OccupancyGrid(data, float(resolution), origin)


def load_image_map(path: str | os.PathLike, resolution: float, *, free_threshold: int = 250,
                   origin: tuple[float, float, float] = (0.0, 0.0, 0.0),
                   unknown_tolerance: int | None = None) -> OccupancyGrid:
    """An occupancy grid from a map image: grey >= ``free_threshold`` free (0), the rest
    occupied (100). ``resolution`` is metres per pixel (there is no YAML to say it).

    With ``unknown_tolerance`` (grey levels, e.g. 3), the most common grey below
    ``free_threshold`` and the greys within ``unknown_tolerance`` of it are unknown (-1)
    instead: the background of a rendered SLAM map (205 or 230 in the raw-map benchmark)."""
    if unknown_tolerance is not None and unknown_tolerance < 0:
        raise MapValueError(f"unknown_tolerance must be >= 0 grey levels, got {unknown_tolerance}")
    _check_resolution(resolution)
    grey = read_grey_image(path)
    unknown = None
    if unknown_tolerance is not None and (grey < free_threshold).any():
        unknown = int(np.argmax(np.bincount(grey[grey < free_threshold], minlength=256)))
    return grid_from_grey(grey, resolution, ImageLevels(free_threshold, unknown, unknown_tolerance or 0), origin)


def read_image_map(path: str | os.PathLike, resolution: float, *,
                   origin: tuple[float, float, float] = (0.0, 0.0, 0.0)) -> tuple[OccupancyGrid, ImageLevels]:
    """An occupancy grid from a map image with the levels the image itself shows
    (:func:`image_levels`), and those levels (to say how it was read)."""
    _check_resolution(resolution)
    grey = read_grey_image(path)
    levels = image_levels(grey)
    return grid_from_grey(grey, resolution, levels, origin), levels
