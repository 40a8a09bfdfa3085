"""Stable room ids while a map grows: the rooms of a new segmentation take the ids of the
rooms of a previous one they overlap.

A robot that explores re-segments its map as it grows. Without care every run numbers the
rooms afresh, so "room 3" is a different room after each update. :func:`keep_ids` matches
the new segments to the previous rooms one to one by their overlap (the Hungarian method,
:func:`scipy.optimize.linear_sum_assignment`, maximising the cells shared) and gives each
matched segment its previous id; a pair is a match only if the shared cells are at least
``min_share`` of the smaller of the two (a room that grew as more of it was seen keeps its
id; a room that split keeps it for its larger part). Unmatched segments get fresh ids above
every previous id, so an id never changes meaning.

With the new map's free cells given (``free``), a previous room that is still in view and whose
cells are still free (at least ``still`` of them) *did not change*: it keeps its previous cells
and id exactly, whatever the new segmentation drew there, so that the noise of re-segmenting an
unchanged part of the map does not rename or reshape its rooms. Newly seen space is segmented
afresh; where it continues a kept room, the segment holding it matches that room and takes its
id. The price: a room the previous segmentation got wrong (two rooms as one) stays wrong while
its cells stay free, unless the new segmentation joins it with a neighbour almost whole
(``joined_share``).

The two label images are aligned through the map frame: both grids must have the same
resolution and orientation; the new one may extend beyond the old one on any side.
"""

from __future__ import annotations

import numpy as np

from ..core.errors import MapValueError
from ..core.grid import OccupancyGrid


def _offset(grid: OccupancyGrid, previous: OccupancyGrid) -> tuple[int, int]:
    """``(row, col)`` of the previous grid's cell (0, 0) in the new grid's cells."""
    if abs(grid.resolution - previous.resolution) > 1e-9 * max(grid.resolution, 1.0):
        raise MapValueError(f"the previous map has resolution {previous.resolution} m/cell, the new one "
                            f"{grid.resolution}; room ids can only be kept between maps of one resolution")
    if abs(grid.origin[2] - previous.origin[2]) > 1e-6:
        raise MapValueError(f"the previous map's origin yaw is {previous.origin[2]} rad, the new one's "
                            f"{grid.origin[2]}; room ids can only be kept between maps of one orientation")
    res = grid.resolution
    # map_server convention: row 0 is the top, the origin the bottom-left corner
    dc = (previous.origin[0] - grid.origin[0]) / res
    dr_bottom = (previous.origin[1] - grid.origin[1]) / res
    row = grid.height - previous.height - dr_bottom
    return int(round(row)), int(round(dc))


def keep_ids(labels: np.ndarray, previous: np.ndarray, *, grid: OccupancyGrid | None = None,
             previous_grid: OccupancyGrid | None = None, min_share: float = 0.5,
             free: np.ndarray | None = None, still: float = 0.95, joined_share: float = 0.9) -> np.ndarray:
    """``labels`` (``(row, col)`` room ids, 0 = none) renumbered to keep the ids of ``previous``.

    Parameters
    ----------
    labels : (H, W) int array
        The new segmentation.
    previous : (h, w) int array
        The previous one: room ids, 0 = none.
    grid, previous_grid : OccupancyGrid, optional
        The grids of the two, to align them through the map frame (same resolution and yaw);
        without them both images share their bottom-left cell (as map_server images of one
        origin do).
    min_share : float
        The cells two rooms share, as a fraction of the smaller one, for them to match.
    free : (H, W) bool array, optional
        The new map's free cells: previous rooms that did not change keep their cells (above).
    still : float
        The share of a previous room's cells still free for the room to count as unchanged.
    joined_share : float
        Unchanged rooms are kept apart unless one new segment holds at least this share of
        each of two or more of them (then the new segmentation, which joins them, wins).

    Returns
    -------
    np.ndarray
        ``uint16`` labels: matched rooms carry their previous id, the others fresh ids above
        the largest previous id (in order of their new id).

    Examples
    --------
    >>> old = np.zeros((4, 6), int); old[:, :3] = 7; old[:, 3:] = 2
    >>> new = np.zeros((4, 8), int); new[:, :3] = 1; new[:, 3:6] = 2; new[:, 6:] = 3
    >>> keep_ids(new, old)[0].tolist()
    [7, 7, 7, 2, 2, 2, 8, 8]
    """
    from scipy.optimize import linear_sum_assignment

    new = np.asarray(labels).astype(np.int64)
    old = np.asarray(previous).astype(np.int64)
    if new.ndim != 2 or old.ndim != 2:
        raise MapValueError(f"label images must be 2D, got shapes {new.shape} and {old.shape}")
    if new.min(initial=0) < 0 or old.min(initial=0) < 0:
        raise MapValueError("room ids must be >= 0")
    if grid is not None and previous_grid is not None:
        if grid.shape != new.shape or previous_grid.shape != old.shape:
            raise MapValueError("each label image must have its grid's shape")
        r0, c0 = _offset(grid, previous_grid)
    else:
        r0, c0 = new.shape[0] - old.shape[0], 0
    top_old = int(old.max(initial=0))
    top_new = int(new.max(initial=0))
    if top_old > 65535 or top_new > 65535:
        raise MapValueError("room ids must fit in 16 bits")
    lut = np.zeros(top_new + 1, np.int64)
    present = np.bincount(new.ravel(), minlength=top_new + 1) > 0
    present[0] = False
    # the common window of the two images
    rs, cs = max(0, r0), max(0, c0)
    re, ce = min(new.shape[0], r0 + old.shape[0]), min(new.shape[1], c0 + old.shape[1])
    if top_old and top_new and re > rs and ce > cs:
        a = new[rs:re, cs:ce].ravel()
        b = old[rs - r0:re - r0, cs - c0:ce - c0].ravel()
        both = (a > 0) & (b > 0)
        inter = np.bincount(a[both] * (top_old + 1) + b[both],
                            minlength=(top_new + 1) * (top_old + 1)).reshape(top_new + 1, top_old + 1)
        rows, cols = linear_sum_assignment(inter, maximize=True)
        size_new = np.bincount(new.ravel(), minlength=top_new + 1)
        size_old = np.bincount(old.ravel(), minlength=top_old + 1)
        for i, j in zip(rows.tolist(), cols.tolist(), strict=True):
            if i and j and inter[i, j] > 0 and inter[i, j] >= min_share * min(size_new[i], size_old[j]):
                lut[i] = j
    fresh = np.flatnonzero(present & (lut == 0))
    lut[fresh] = np.arange(top_old + 1, top_old + 1 + len(fresh))
    if lut.max(initial=0) > 65535:
        raise MapValueError("room ids must fit in 16 bits")
    out = lut[new]
    if free is not None and top_old and re > rs and ce > cs:
        if free.shape != new.shape:
            raise MapValueError(f"free mask has shape {free.shape}, the labels {new.shape}")
        aligned = np.zeros(new.shape, np.int64)
        aligned[rs:re, cs:ce] = old[rs - r0:re - r0, cs - c0:ce - c0]
        ids = aligned.ravel()
        n_old = np.bincount(ids, minlength=top_old + 1)
        free_now = np.bincount(ids, weights=free.ravel().astype(np.float64), minlength=top_old + 1)
        whole = np.bincount(old.ravel(), minlength=top_old + 1)  # rooms partly out of view changed
        steady = (n_old > 0) & (free_now >= still * n_old) & (n_old == whole)
        steady[0] = False
        # old rooms that the new segmentation joins (one new segment holds ``joined_share`` of
        # each of two or more of them) are not kept apart: the old split was the error
        both = (aligned > 0) & (new > 0)
        pair = np.bincount(aligned[both] * (top_new + 1) + new[both],
                           minlength=(top_old + 1) * (top_new + 1)).reshape(top_old + 1, top_new + 1)
        host = pair.argmax(axis=1)
        held = pair[np.arange(top_old + 1), host] >= joined_share * np.maximum(n_old, 1)
        joined = np.bincount(host[held & steady], minlength=top_new + 1) >= 2
        steady &= ~(held & joined[host])
        lock = steady[aligned]
        out = np.where(lock, aligned, out)
    return out.astype(np.uint16)
