"""Doors between the segments of a room label image.

Two rooms are adjacent where a cell of one touches a cell of the other (4-neighbours). Each
connected stretch of such contacts between the same two rooms is one door: its centre is the
contact cell nearest the stretch's mean (so the door stands on a free cell), its width the
stretch's extent along its principal axis plus one cell, and its yaw the direction of that
axis in the map frame.
"""

from __future__ import annotations

import math

import cv2
import numpy as np

from ..grid import OccupancyGrid
from ..semantic_map import Door, DoorKind


def find_doors(labels: np.ndarray, grid: OccupancyGrid, *, min_width: float | None = None) -> list[Door]:
    """Doors (ids 1..N) between the rooms of ``labels`` (``(row, col)`` ints, 0 = no room).

    ``min_width`` (metres, default two cells) drops contacts narrower than that, such as
    two rooms touching at one corner cell.
    """
    if labels.shape != grid.shape:
        raise ValueError(f"labels have shape {labels.shape}, the grid {grid.shape}")
    res = grid.resolution
    min_w = 2 * res if min_width is None else float(min_width)
    lab = labels.astype(np.int64, copy=False)
    h, w = lab.shape
    rows, cols, pairs = [], [], []
    for (dr, dc) in ((0, 1), (1, 0)):
        a, b = lab[: h - dr, : w - dc], lab[dr:, dc:]
        m = (a != b) & (a > 0) & (b > 0)
        r, c = np.nonzero(m)
        x, y = a[m], b[m]
        key = np.minimum(x, y) << 32 | np.maximum(x, y)
        # both cells of the contact belong to the door
        rows += [r, r + dr]
        cols += [c, c + dc]
        pairs += [key, key]
    if not rows or sum(len(r) for r in rows) == 0:
        return []
    rr, cc, kk = np.concatenate(rows), np.concatenate(cols), np.concatenate(pairs)
    mask = np.zeros((h, w), np.uint8)
    mask[rr, cc] = 1
    _, comp = cv2.connectedComponents(mask, connectivity=8, ltype=cv2.CV_32S)
    # one group per (connected stretch, room pair)
    group = comp[rr, cc].astype(np.int64) << 40 | np.unique(kk, return_inverse=True)[1].astype(np.int64)
    order = np.argsort(group, kind="stable")
    rr, cc, kk, group = rr[order], cc[order], kk[order], group[order]
    cuts = np.flatnonzero(np.diff(group)) + 1
    doors: list[Door] = []
    for s, e in zip(np.r_[0, cuts].tolist(), np.r_[cuts, len(group)].tolist(), strict=True):
        # a cell touching the other room on two sides is listed twice: harmless for the extent
        x, y = grid.cell_to_world(rr[s:e], cc[s:e])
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
            continue
        i = int(np.argmin(((pts - mean) ** 2).sum(axis=1)))
        k = int(kk[s])
        yaw = math.atan2(float(axis[1]), float(axis[0]))
        if yaw <= -math.pi / 2 or yaw > math.pi / 2:  # one direction per line: yaw in (-pi/2, pi/2]
            yaw = yaw + math.pi if yaw <= -math.pi / 2 else yaw - math.pi
        doors.append(Door(id=len(doors) + 1, rooms=(k >> 32, k & 0xFFFFFFFF),
                          center=(round(float(pts[i, 0]), 4), round(float(pts[i, 1]), 4)),
                          width=round(width, 4), yaw=round(yaw, 6), kind=DoorKind.DOOR))
    return doors
