"""The ``segment`` verb (the rooms of a grid), and the ``--method`` option ``build`` shares."""

from __future__ import annotations

import math
from collections.abc import Callable
from pathlib import Path
from typing import Any

import click
import numpy as np

from ..core.errors import IntelliMoveError
from ..rooms import DEFAULT_METHOD, METHODS, previous_offset, segment_rooms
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
@click.option("--free-threshold", type=click.IntRange(1, 255), default=None,
              help="Images only: grey at or above this is free (default: read from the image, see below).")
@click.option("--unknown-tolerance", type=click.IntRange(0, 255), default=None,
              help="Images only: the most common non-free grey (a SLAM render's background) and greys within "
                   "this many levels of it are unknown, not obstacles (default: read from the image).")
@click.option("--previous", type=PATH, default=None,
              help="An earlier segmentation of this map (a bundle directory, or a room-id PNG written by segment): "
                   "rooms that overlap one of its rooms keep its id; new rooms get fresh ids. A bundle is aligned "
                   "through the map frame when MAP is a map.yaml; a PNG (or any previous for an image MAP) by the "
                   "shift that best lays its rooms onto MAP's free space, so a map may grow on any side.")
def segment(map_path: Path, method: str, output: Path, resolution: float | None, free_threshold: int | None,
            unknown_tolerance: int | None, previous: Path | None) -> None:
    """Segment MAP (map.yaml, or an image) into rooms: one id per room, 0 = none.

    An image's greys are read from its histogram unless --free-threshold or --unknown-tolerance
    say otherwise: a grey holding 10 % of the pixels between 100 and 239 (map_saver's 205, a
    rendered SLAM map's background) is unknown, grey 231 and up free, the rest obstacles; an image
    without such a grey (a drawing) is free from 250 up. Free space outside the building (laser
    rays through windows and doors) is left out (0) and reported as exterior."""
    from PIL import Image

    from ..io.atomic import atomic_file, check_output_path
    from ..io.image_map import load_image_map, read_image_map
    from ..io.mapserver import load_map

    if output.suffix.lower() != ".png":
        raise IntelliMoveError(f"{output}: the output must be a .png file (16-bit room ids)")
    check_output_path(output, "-o/--output")
    read_as = ""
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
        if free_threshold is None and unknown_tolerance is None:
            grid, levels = read_image_map(map_path, resolution)
            read_as = f"read as {levels.describe()}; "
        else:
            grid = load_image_map(map_path, resolution, free_threshold=free_threshold or 250,
                                  unknown_tolerance=unknown_tolerance)
    prev_labels, prev_grid = _previous(previous)
    if map_path.suffix.lower() not in (".yaml", ".yml"):
        prev_grid = None  # an image has no origin: align by content
    offset = None
    if prev_labels is not None:
        offset = previous_offset(prev_labels, grid.free, grid=grid if prev_grid is not None else None,
                                 previous_grid=prev_grid)
    seg = segment_rooms(grid, method, source=str(map_path), previous=prev_labels, previous_grid=prev_grid,
                        previous_offset=offset)
    if not output.parent.is_dir():
        raise IntelliMoveError(f"{output}: folder {output.parent} does not exist")
    with atomic_file(output) as handle:
        Image.fromarray(seg.labels).save(handle, format="PNG")
    area = float(grid.free.sum()) * grid.resolution ** 2
    outside = seg.exterior_area(grid.resolution)
    extra = f", {outside:.0f} m^2 of it exterior (label 0)" if outside > 0 else ""
    kept = ""
    if prev_labels is not None:
        old = set(np.unique(prev_labels).tolist()) - {0}
        now = set(np.unique(seg.labels).tolist()) - {0}
        how = "through the map frame" if prev_grid is not None else "by its rooms"
        assert offset is not None
        kept = (f"; {len(now & old)} room ids kept from {previous.name if previous else ''}, {len(now - old)} new "
                f"(aligned {how}: its cell (0, 0) at row {offset[0]}, col {offset[1]})")
    out.print(f"{map_path.name}: {seg.n_rooms} rooms, {len(seg.doors)} doors in {area:.0f} m^2 of free space{extra} "
              f"({read_as}{method}, {seg.seconds:.2f} s) -> {output}{kept}")


def _previous(path: Path | None) -> tuple[Any, Any]:
    """``(labels, grid)`` of ``--previous``: a bundle's room labels and grid, or a PNG's ids and None."""
    if path is None:
        return None, None
    from ..io.bundle import load_bundle, read_room_ids

    if path.is_dir():
        smap = load_bundle(path)
        return smap.room_labels, smap.grid
    if path.suffix.lower() != ".png":
        raise IntelliMoveError(f"{path}: --previous must be a bundle directory or a room-id .png written by segment")
    return read_room_ids(path), None
