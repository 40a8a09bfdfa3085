"""Opening map images safely: the size is checked from the header before any pixel is decoded.

Every reader of a map image (map_server images, plain map images, a bundle's ``rooms.png``)
opens it through :func:`open_image`. Pillow's own decompression-bomb guard (a warning above
~89 M pixels, an error above ~179 M) is replaced by IntelliMove's single limit,
:data:`intellimove.core.grid.MAX_CELLS`, so that no Pillow warning is ever printed and the
message names the file, its size and the limit.
"""

from __future__ import annotations

import warnings
from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path

from PIL import Image, UnidentifiedImageError

from ..core.errors import MapFormatError
from ..core.grid import MAX_CELLS

#: What Pillow raises for a file that is not a readable image (or a truncated one).
IMAGE_ERRORS = (UnidentifiedImageError, OSError, SyntaxError, ValueError, Image.DecompressionBombError)


def check_image_size(width: int, height: int, path: Path, max_cells: int | None = None) -> None:
    """Raise :class:`MapFormatError` naming ``path`` when ``width * height`` exceeds ``max_cells``
    (default :data:`MAX_CELLS`, looked up at each call)."""
    if max_cells is None:
        max_cells = MAX_CELLS
    if width * height > max_cells:
        raise MapFormatError(
            f"{path}: image of {width} x {height} pixels ({width * height:,} cells) is larger than the limit of "
            f"{max_cells:,} cells")


@contextmanager
def open_image(path: Path, max_cells: int | None = None) -> Iterator[Image.Image]:
    """``Image.open(path)`` with its header size checked against ``max_cells`` (cells = pixels)
    before the caller decodes it; Pillow's bomb warning and error are silenced (ours is stricter)."""
    old = Image.MAX_IMAGE_PIXELS
    Image.MAX_IMAGE_PIXELS = None  # the header is checked below, against a smaller limit
    try:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", Image.DecompressionBombWarning)
            img = Image.open(path)
    finally:
        Image.MAX_IMAGE_PIXELS = old
    with img:
        check_image_size(img.width, img.height, path, max_cells)
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", Image.DecompressionBombWarning)
            yield img
