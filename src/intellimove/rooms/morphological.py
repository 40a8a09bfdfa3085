"""Morphological room segmentation (Bormann et al. 2016, after Fabrizi and Saffiotti).

The free space is eroded one cell at a time. Whenever a connected part of the eroded free
space has an area between ``room_area_min`` and ``room_area_max``, it becomes the seed of a
room and is taken out of the erosion. Erosion stops when nothing is left; the seeds then
grow back over the free space (a wavefront), so every reachable free cell joins a room.

Eroding ``k`` times by a 3x3 square leaves exactly the cells whose chessboard distance to
the nearest non-free cell exceeds ``k``, so the loop thresholds one distance transform
instead of eroding ``k`` times.
"""

from __future__ import annotations

import cv2
import numpy as np

from ._common import cells2, components, finish


def segment(free: np.ndarray, resolution: float, *, room_area_min: float = 0.8, room_area_max: float = 47.0,
            speck_area: float = 0.25) -> np.ndarray:
    """Room labels (int32, 0 = no room) of the boolean ``(row, col)`` mask ``free``.

    Parameters
    ----------
    free : (H, W) bool array
        Free cells.
    resolution : float
        Cell size in metres.
    room_area_min, room_area_max : float
        Area range (m²) in which an eroded part is taken as a room seed.
    speck_area : float
        Free components of at most this area (m²) with no seed are noise and stay 0.
    """
    lo, hi = cells2(room_area_min, resolution), cells2(room_area_max, resolution)
    padded = np.pad(free, 1).astype(np.uint8)
    chess = cv2.distanceTransform(padded, cv2.DIST_C, 3)[1:-1, 1:-1]
    seeds = np.zeros(free.shape, np.int32)
    taken = np.zeros(free.shape, bool)
    next_id = 1
    for k in range(1, int(chess.max(initial=0)) + 1):
        mask = (chess >= k) & ~taken
        if not mask.any():
            break
        n, comp, area = components(mask)
        good = np.flatnonzero((area >= lo) & (area <= hi))
        good = good[good > 0]
        if len(good) == 0:
            continue
        lut = np.zeros(n, np.int32)
        lut[good] = np.arange(next_id, next_id + len(good), dtype=np.int32)
        next_id += len(good)
        new = lut[comp]
        seeds = np.where(new > 0, new, seeds)
        taken |= new > 0
    return finish(seeds, free, resolution, speck_area=speck_area)
