"""Room assignment: which room holds a mapped object."""

from __future__ import annotations

import math

import numpy as np

from ..core.semantic_map import SemanticMap

#: How far (m) from a point to look for a room cell when the point itself is in none
#: (an estimate that fell on a wall cell or just outside the labelled area).
ROOM_SEARCH = 1.0


def assign_room(smap: SemanticMap, x: float, y: float, *, search: float = ROOM_SEARCH) -> int | None:
    """The id of the room whose cell holds map point ``(x, y)`` (m); if that cell is in no
    room, the room of the nearest labelled cell within ``search`` metres; else ``None``."""
    room = smap.room_at(x, y)
    if room is not None:
        return room
    grid = smap.grid
    row, col = (int(v) for v in grid.world_to_cell(x, y))
    k = math.ceil(search / grid.resolution)
    h, w = grid.shape
    r0, c0 = max(0, row - k), max(0, col - k)
    r1, c1 = min(h, row + k + 1), min(w, col + k + 1)
    if r0 >= r1 or c0 >= c1:
        return None
    win = smap.room_labels[r0:r1, c0:c1]
    rr, cc = np.nonzero(win)
    if len(rr) == 0:
        return None
    cx, cy = grid.cell_to_world(rr + r0, cc + c0)
    d = np.hypot(cx - x, cy - y)
    i = int(np.argmin(d))
    return int(win[rr[i], cc[i]]) if d[i] <= search else None
