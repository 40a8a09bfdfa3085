"""The resolution of a map image that does not say it, estimated from its doors.

Doorways are the one length buildings share: about ``door`` metres (1.0 m by default: the
clear width of a doorway plus the frame that a laser map shows as free). The estimate is a
fixed point: segment the map at a guessed resolution, take the doors between two rooms of
at least ``min_room_area`` m² that are ``0.5 .. 1.4 m`` wide at that guess, and set the
resolution so that their median width in cells is ``door`` metres; repeat ``rounds`` times.
The method's parameters are metres, so a wrong guess moves the doors it finds; the fixed
point is where the doors it finds have door width.
"""

from __future__ import annotations

import numpy as np

from ..core.errors import MapValueError
from ..core.grid import OccupancyGrid


def estimate_resolution(grid: OccupancyGrid, *, guess: float = 0.05, door: float = 1.0, rounds: int = 3,
                        min_room_area: float = 4.0) -> tuple[float, int]:
    """``(resolution m/cell, doors used)`` of ``grid``'s cells, ignoring ``grid.resolution``.

    Returns ``(guess, 0)`` when no door-sized passage between two rooms is found.
    """
    from . import segment_rooms

    if not (guess > 0 and door > 0 and rounds >= 1):
        raise MapValueError("guess, door must be > 0 m and rounds >= 1")
    res, used = float(guess), 0
    for _ in range(rounds):
        seg = segment_rooms(OccupancyGrid(grid.data, res, grid.origin))
        area = seg.areas(res)
        widths = np.array([d.width for d in seg.doors if 0.5 <= d.width <= 1.4
                           and min(area[d.rooms[0] - 1], area[d.rooms[1] - 1]) >= min_room_area]) / res
        if not len(widths):
            break
        used = len(widths)
        new = door / float(np.median(widths))
        if abs(new - res) < 1e-3 * res:
            res = new
            break
        res = min(max(new, 0.005), 0.2)
    return res, used
