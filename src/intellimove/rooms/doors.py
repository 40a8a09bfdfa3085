"""Doors between the segments of a room label image.

Two rooms are adjacent where a cell of one touches a cell of the other (4-neighbours). Each
connected stretch of such contacts between the same two rooms is one door: its centre is the
contact cell nearest the stretch's mean (so the door stands on a free cell), its width the
stretch's extent along its principal axis plus one cell, and its yaw the direction of that
axis in the map frame. A stretch wider than :data:`OPENING_WIDTH` is an open cut between two
spaces (``DoorKind.OPENING``) rather than a doorway.
"""

from __future__ import annotations

import math

import cv2
import numpy as np

from ..core.errors import MapValueError
from ..core.grid import OccupancyGrid
from ..core.semantic_map import DEFAULT_ROBOT_RADIUS, Door, DoorKind

#: Contacts wider than this (m) are open cuts between spaces (``DoorKind.OPENING``), not doorways.
OPENING_WIDTH = 2.0
#: Contacts narrower than this (m) are no door: the width of a robot of the default radius, the
#: narrowest passage one fits through. Rooms of a SLAM map touch through holes in a wall seen in
#: pieces (0.05-0.2 m); a doorway is wider.
MIN_WIDTH = 2 * DEFAULT_ROBOT_RADIUS


def find_doors(labels: np.ndarray, grid: OccupancyGrid, *, min_width: float | None = None,
               opening_width: float = OPENING_WIDTH) -> list[Door]:
    """Doors (ids 1..N) between the rooms of ``labels`` (``(row, col)`` ints, 0 = no room).

    ``min_width`` (metres, default :data:`MIN_WIDTH`, at least two cells) drops contacts
    narrower than that, such as two rooms touching at one corner cell or through a hole in a
    wall. Contacts wider than ``opening_width`` metres
    are of kind ``opening`` (an open cut), the others ``door``.
    """
    if labels.shape != grid.shape:
        raise MapValueError(f"labels have shape {labels.shape}, the grid {grid.shape}")
    res = grid.resolution
    min_w = max(MIN_WIDTH, 2 * res) if min_width is None else float(min_width)
    lab = np.asarray(labels)
    h, w = lab.shape
    rows, cols, pairs = [], [], []
    for (dr, dc) in ((0, 1), (1, 0)):
        a, b = lab[: h - dr, : w - dc], lab[dr:, dc:]
        m = (a != b) & (a > 0) & (b > 0)
        r, c = np.nonzero(m)
        x, y = a[r, c].astype(np.int64), b[r, c].astype(np.int64)
        key = np.minimum(x, y) << 32 | np.maximum(x, y)
        # both cells of the contact belong to the door
        rows += [r, r + dr]
        cols += [c, c + dc]
        pairs += [key, key]
    rr, cc, kk = np.concatenate(rows), np.concatenate(cols), np.concatenate(pairs)
    if len(rr) == 0:
        return []
    order = np.lexsort((cc, rr, kk))
    rr, cc, kk = rr[order], cc[order], kk[order]
    cuts = np.flatnonzero(np.diff(kk)) + 1
    doors: list[Door] = []
    for s, e in zip(np.r_[0, cuts].tolist(), np.r_[cuts, len(kk)].tolist(), strict=True):
        # the contact cells of one pair of rooms, split into connected stretches in a crop
        pr, pc = rr[s:e], cc[s:e]
        r0, c0 = int(pr.min()), int(pc.min())
        crop = np.zeros((int(pr.max()) - r0 + 3, int(pc.max()) - c0 + 3), np.uint8)
        crop[pr - r0 + 1, pc - c0 + 1] = 1
        _, comp = cv2.connectedComponents(crop, connectivity=8, ltype=cv2.CV_32S)
        stretch = comp[pr - r0 + 1, pc - c0 + 1]
        k = int(kk[s])
        for sid in np.unique(stretch).tolist():
            sel = stretch == sid
            door = _door(grid, pr[sel], pc[sel], k, len(doors) + 1, res, min_w, opening_width)
            if door is not None:
                doors.append(door)
    return doors


def _door(grid: OccupancyGrid, rows: np.ndarray, cols: np.ndarray, pair: int, door_id: int, res: float,
          min_w: float, opening_w: float) -> Door | None:
    """The door of one stretch of contact cells (a cell touching the other room on two
    sides is listed twice: harmless for the extent)."""
    x, y = grid.cell_to_world(rows, cols)
    pts = np.stack([np.asarray(x, float), np.asarray(y, float)], axis=1)
    mean = pts.mean(axis=0)
    if len(pts) >= 2:
        evals, evecs = np.linalg.eigh(np.cov((pts - mean).T))
        axis = evecs[:, int(np.argmax(evals))]
    else:
        axis = np.array([1.0, 0.0])
    proj = (pts - mean) @ axis
    width = float(proj.max() - proj.min()) + res
    if width < min_w - 1e-9:
        return None
    i = int(np.argmin(((pts - mean) ** 2).sum(axis=1)))
    yaw = math.atan2(float(axis[1]), float(axis[0]))
    if yaw <= -math.pi / 2 or yaw > math.pi / 2:  # one direction per line: yaw in (-pi/2, pi/2]
        yaw = yaw + math.pi if yaw <= -math.pi / 2 else yaw - math.pi
    return Door(id=door_id, rooms=(pair >> 32, pair & 0xFFFFFFFF),
                center=(round(float(pts[i, 0]), 4), round(float(pts[i, 1]), 4)),
                width=round(width, 4), yaw=round(yaw, 6),
                kind=DoorKind.OPENING if width > opening_w else DoorKind.DOOR)
