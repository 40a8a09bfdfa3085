"""Plain map images (no YAML) read with the room-segmentation benchmark's convention.

Pixels with grey >= ``free_threshold`` (250) are free, every other pixel is an obstacle;
there is no unknown class, unless ``unknown_tolerance`` is given: then the image's most common
non-free grey (the background of a SLAM map's render) and the greys within that many levels of
it are unknown cells. Grey is ITU-R 601 luma. Images must be grey-valued: an RGB
image in which some pixel's channels differ is rejected, as is an image with transparent
pixels or one larger than :data:`~intellimove.core.grid.MAX_CELLS` (checked from the header).
"""

from __future__ import annotations

import math
import os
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


def load_image_map(path: str | os.PathLike, resolution: float, *, free_threshold: int = 250,
                   origin: tuple[float, float, float] = (0.0, 0.0, 0.0),
                   unknown_tolerance: int | None = None) -> OccupancyGrid:
    """An occupancy grid from a map image: grey >= ``free_threshold`` free (0), the rest
    occupied (100). ``resolution`` is metres per pixel (there is no YAML to say it).

    With ``unknown_tolerance`` (grey levels, e.g. 3), the most common grey below
    ``free_threshold`` and the greys within ``unknown_tolerance`` of it are unknown (-1)
    instead: the background of a rendered SLAM map (205 or 230 in the raw-map benchmark)."""
    if isinstance(resolution, bool) or not isinstance(resolution, int | float) or not (
            math.isfinite(resolution) and resolution > 0):
        raise MapValueError(f"resolution must be a finite number > 0 (metres/pixel), got {brief(resolution)}")
    grey = read_grey_image(path)
    free = grey >= free_threshold
    data = np.where(free, FREE, OCCUPIED).astype(np.int8)
    if unknown_tolerance is not None and not free.all():
        if unknown_tolerance < 0:
            raise MapValueError(f"unknown_tolerance must be >= 0 grey levels, got {unknown_tolerance}")
        background = int(np.argmax(np.bincount(grey[~free], minlength=256)))
        data[~free & (np.abs(grey.astype(np.int16) - background) <= unknown_tolerance)] = UNKNOWN
    return OccupancyGrid(data, float(resolution), origin)
