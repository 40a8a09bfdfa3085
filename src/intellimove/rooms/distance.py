"""Distance-transform room segmentation (Bormann et al. 2016).

The clearance (distance from each free cell to the nearest obstacle) is thresholded at every
level from 0 up to its maximum. At each level the connected parts of the cells above the
threshold whose area lies between ``room_area_min`` and ``room_area_max`` are counted; the
level with the most such parts wins and its parts become the room seeds, which then grow
back over the free space (a wavefront).
"""

from __future__ import annotations

import numpy as np

from ._common import cells, cells2, clearance, components, finish


def segment(free: np.ndarray, resolution: float, *, room_area_min: float = 0.35, room_area_max: float = 163.0,
            step: float = 0.05, speck_area: float = 0.25) -> np.ndarray:
    """Room labels (int32, 0 = no room) of the boolean ``(row, col)`` mask ``free``.

    Parameters
    ----------
    free : (H, W) bool array
        Free cells.
    resolution : float
        Cell size in metres.
    room_area_min, room_area_max : float
        Area range (m²) of a part that counts as a room at a threshold.
    step : float
        Spacing of the thresholds in metres (at least one cell).
    speck_area : float
        Free components of at most this area (m²) with no seed are noise and stay 0.
    """
    lo, hi = cells2(room_area_min, resolution), cells2(room_area_max, resolution)
    dist = clearance(free)
    inc = max(cells(step, resolution), 1.0)
    best: tuple[int, np.ndarray | None] = (0, None)
    t = 0.0
    top = float(dist.max(initial=0.0))
    while t < top:
        n, comp, area = components(dist > t)
        good = np.flatnonzero((area >= lo) & (area <= hi))
        good = good[good > 0]
        if len(good) > best[0]:
            lut = np.zeros(n, np.int32)
            lut[good] = np.arange(1, len(good) + 1, dtype=np.int32)
            best = (len(good), lut[comp])
        t += inc
    seeds = best[1] if best[1] is not None else np.zeros(free.shape, np.int32)
    return finish(seeds, free, resolution, speck_area=speck_area)
