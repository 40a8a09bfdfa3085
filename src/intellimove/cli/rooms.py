"""The ``segment`` verb (the rooms of a grid), and the ``--method`` option ``build`` shares."""

from __future__ import annotations

import math
from collections.abc import Callable
from pathlib import Path
from typing import Any

import click

from ..core.errors import IntelliMoveError
from ..rooms import DEFAULT_METHOD, METHODS, segment_rooms
from ._output import PATH, out

#: ``--method`` choices: the segmentation methods, the default first.
METHOD_CHOICES = (DEFAULT_METHOD, *(m for m in METHODS if m != DEFAULT_METHOD))


def method_option(f: Callable[..., Any]) -> Callable[..., Any]:
    """``--method``: the room segmentation method (:data:`intellimove.rooms.METHODS`)."""
    return click.option("--method", type=click.Choice(METHOD_CHOICES), default=DEFAULT_METHOD, show_default=True,
                        help="Room segmentation method (see docs/rooms.md).")(f)


@click.command("segment")
@click.argument("map_path", metavar="MAP", type=PATH)
@method_option
@click.option("-o", "--output", type=PATH, required=True, help="16-bit PNG of room ids to write.")
@click.option("--resolution", type=float, default=None,
              help="Metres per pixel; required when MAP is an image rather than a map.yaml.")
def segment(map_path: Path, method: str, output: Path, resolution: float | None) -> None:
    """Segment MAP (map.yaml, or an image: grey >= 250 free) into rooms: one id per room, 0 = none."""
    from PIL import Image

    from ..io.atomic import atomic_file, check_output_path
    from ..io.image_map import load_image_map
    from ..io.mapserver import load_map

    if output.suffix.lower() != ".png":
        raise IntelliMoveError(f"{output}: the output must be a .png file (16-bit room ids)")
    check_output_path(output, "-o/--output")
    if map_path.suffix.lower() in (".yaml", ".yml"):
        if resolution is not None:
            raise IntelliMoveError(f"{map_path}: --resolution is for images only; a map.yaml gives its own")
        grid = load_map(map_path)
    else:
        if resolution is None:
            raise IntelliMoveError(f"{map_path}: an image needs --resolution (metres per pixel)")
        if not (math.isfinite(resolution) and resolution > 0):
            raise IntelliMoveError(f"{map_path}: --resolution must be a finite number > 0 (metres per pixel), "
                                   f"got {resolution}")
        grid = load_image_map(map_path, resolution)
    seg = segment_rooms(grid, method, source=str(map_path))
    if not output.parent.is_dir():
        raise IntelliMoveError(f"{output}: folder {output.parent} does not exist")
    with atomic_file(output) as handle:
        Image.fromarray(seg.labels).save(handle, format="PNG")
    area = float(grid.free.sum()) * grid.resolution ** 2
    out.print(f"{map_path.name}: {seg.n_rooms} rooms, {len(seg.doors)} doors in {area:.0f} m^2 of free space "
              f"({method}, {seg.seconds:.2f} s) -> {output}")
