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

The two label images are aligned through the map frame when both grids are given (same
resolution and orientation); the new one may extend beyond the old one on any side. Without
them (a room-id PNG has no origin) the shift that best lays the previous rooms onto the new map's
free cells is found by FFT cross-correlation (:func:`translation_offset`), so a map that grew to
the left or downwards is still aligned; where several shifts fit equally well (a map that did
not move), the shared bottom-left cell wins.
"""

from __future__ import annotations

import cv2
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


def translation_offset(previous: np.ndarray, current: np.ndarray, *,
                       prefer: tuple[int, int] | None = None) -> tuple[int, int]:
    """``(row, col)`` of ``previous``'s cell (0, 0) in ``current``'s cells: the shift (whole
    cells, no rotation) that best lays the mask ``previous`` onto the mask ``current``, as the
    peak of their FFT cross-correlation (the cells the two share), for partial maps of one
    exploration saved as images of different sizes. ``prefer``: a shift returned when it shares
    as many cells as the peak (ties, e.g. a map that did not move).

    Examples
    --------
    >>> cur = np.zeros((8, 9), bool); cur[1:7, 2:4] = True; cur[5:7, 2:8] = True   # an L
    >>> translation_offset(cur[1:7, 2:6], cur)       # before, the L's foot was shorter
    (1, 2)
    """
    prev = np.asarray(previous, bool)
    cur = np.asarray(current, bool)
    if prev.ndim != 2 or cur.ndim != 2:
        raise MapValueError(f"translation_offset needs two 2D masks, got shapes {prev.shape} and {cur.shape}")
    shape = (cv2.getOptimalDFTSize(cur.shape[0] + prev.shape[0]),
             cv2.getOptimalDFTSize(cur.shape[1] + prev.shape[1]))
    a = np.zeros(shape, np.float32)
    a[:cur.shape[0], :cur.shape[1]] = cur
    b = np.zeros(shape, np.float32)
    b[:prev.shape[0], :prev.shape[1]] = prev
    corr = np.fft.irfft2(np.fft.rfft2(a) * np.conj(np.fft.rfft2(b)), s=shape)
    idx = int(np.argmax(corr))
    dy, dx = divmod(idx, shape[1])
    if prefer is not None and corr[prefer[0] % shape[0], prefer[1] % shape[1]] >= corr.flat[idx] - 0.5:
        return int(prefer[0]), int(prefer[1])  # cell counts: within half a cell is a tie
    if dy > shape[0] // 2:
        dy -= shape[0]
    if dx > shape[1] // 2:
        dx -= shape[1]
    return int(dy), int(dx)


def previous_offset(previous: np.ndarray, free: np.ndarray, *, grid: OccupancyGrid | None = None,
                    previous_grid: OccupancyGrid | None = None) -> tuple[int, int]:
    """``(row, col)`` of the previous label image's cell (0, 0) in the new map's cells.

    Through the map frame when both grids are given; otherwise the shift that best lays the
    previous rooms (``previous > 0``) onto the new map's ``free`` cells
    (:func:`translation_offset`), the shared bottom-left cell winning ties.
    """
    old = np.asarray(previous)
    if grid is not None and previous_grid is not None:
        return _offset(grid, previous_grid)
    bottom_left = (free.shape[0] - old.shape[0], 0)
    if not (old > 0).any() or not np.asarray(free).any():
        return bottom_left
    return translation_offset(old > 0, free, prefer=bottom_left)


def keep_ids(labels: np.ndarray, previous: np.ndarray, *, grid: OccupancyGrid | None = None,
             previous_grid: OccupancyGrid | None = None, offset: tuple[int, int] | None = None,
             min_share: float = 0.5, free: np.ndarray | None = None, still: float = 0.95,
             joined_share: float = 0.9) -> np.ndarray:
    """``labels`` (``(row, col)`` room ids, 0 = none) renumbered to keep the ids of ``previous``.

    Parameters
    ----------
    labels : (H, W) int array
        The new segmentation.
    previous : (h, w) int array
        The previous one: room ids, 0 = none.
    grid, previous_grid : OccupancyGrid, optional
        The grids of the two, to align them through the map frame (same resolution and yaw);
        without them the images are aligned by :func:`previous_offset` (cross-correlation of
        the previous rooms with ``free``, or with ``labels > 0`` when ``free`` is not given).
    offset : (row, col), optional
        The previous image's cell (0, 0) in the new image's cells, when known (it then
        overrides both of the above).
    min_share : float
        The cells two rooms share, as a fraction of the smaller one, for them to match.
    free : (H, W) bool array, optional
        The new map's free cells: previous rooms that did not change keep their cells (above);
        no previous id is written on a cell that is not free.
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
    if grid is not None and previous_grid is not None and (grid.shape != new.shape or previous_grid.shape != old.shape):
        raise MapValueError("each label image must have its grid's shape")
    if free is not None and np.shape(free) != new.shape:
        raise MapValueError(f"free mask has shape {np.shape(free)}, the labels {new.shape}")
    if int(old.max(initial=0)) > 65535 or int(new.max(initial=0)) > 65535:
        raise MapValueError("room ids must fit in 16 bits")
    if offset is not None:
        r0, c0 = int(offset[0]), int(offset[1])
    else:
        r0, c0 = previous_offset(old, new > 0 if free is None else np.asarray(free, bool),
                                 grid=grid, previous_grid=previous_grid)
    # ids renumbered densely (0 stays 0): the matrices below are sized by the number of rooms,
    # not by the largest id (a 16-bit PNG may hold ids up to 65535)
    old_ids, old_inv = np.unique(np.concatenate(([0], old.ravel())), return_inverse=True)
    new_ids, new_inv = np.unique(np.concatenate(([0], new.ravel())), return_inverse=True)
    old_c = old_inv[1:].reshape(old.shape)
    new_c = new_inv[1:].reshape(new.shape)
    n_o, n_n = len(old_ids), len(new_ids)  # index 0 is "no room" in both
    top_old = int(old_ids[-1])
    lut = np.zeros(n_n, np.int64)  # dense new index -> output id
    # the common window of the two images
    rs, cs = max(0, r0), max(0, c0)
    re, ce = min(new.shape[0], r0 + old.shape[0]), min(new.shape[1], c0 + old.shape[1])
    overlap = re > rs and ce > cs
    if n_o > 1 and n_n > 1 and overlap:
        a = new_c[rs:re, cs:ce].ravel()
        b = old_c[rs - r0:re - r0, cs - c0:ce - c0].ravel()
        both = (a > 0) & (b > 0)
        inter = np.bincount(a[both] * n_o + b[both], minlength=n_n * n_o).reshape(n_n, n_o)
        rows, cols = linear_sum_assignment(inter, maximize=True)
        size_new = np.bincount(new_c.ravel(), minlength=n_n)
        size_old = np.bincount(old_c.ravel(), minlength=n_o)
        for i, j in zip(rows.tolist(), cols.tolist(), strict=True):
            if i and j and inter[i, j] > 0 and inter[i, j] >= min_share * min(size_new[i], size_old[j]):
                lut[i] = old_ids[j]
    fresh = np.flatnonzero(lut == 0)[1:]  # every new room but the 0 of "no room", in id order
    lut[fresh] = np.arange(top_old + 1, top_old + 1 + len(fresh))
    if lut.max(initial=0) > 65535:
        raise MapValueError(f"{len(fresh)} new rooms need ids above the previous largest id {top_old}; "
                            "room ids must fit in 16 bits")
    out = lut[new_c]
    if free is not None and n_o > 1 and overlap:
        free_b = np.asarray(free, bool)
        aligned = np.zeros(new.shape, np.int64)  # dense previous indices, in the new image's cells
        aligned[rs:re, cs:ce] = old_c[rs - r0:re - r0, cs - c0:ce - c0]
        ids = aligned.ravel()
        n_old = np.bincount(ids, minlength=n_o)
        free_now = np.bincount(ids, weights=free_b.ravel().astype(np.float64), minlength=n_o)
        whole = np.bincount(old_c.ravel(), minlength=n_o)  # rooms partly out of view changed
        steady = (n_old > 0) & (free_now >= still * n_old) & (n_old == whole)
        steady[0] = False
        # old rooms that the new segmentation joins (one new segment holds ``joined_share`` of
        # each of two or more of them) are not kept apart: the old split was the error
        both = (aligned > 0) & (new_c > 0)
        pair = np.bincount(aligned[both] * n_n + new_c[both], minlength=n_o * n_n).reshape(n_o, n_n)
        host = pair.argmax(axis=1)
        held = pair[np.arange(n_o), host] >= joined_share * np.maximum(n_old, 1)
        joined = np.bincount(host[held & steady], minlength=n_n) >= 2
        steady &= ~(held & joined[host])
        lock = steady[aligned] & free_b  # an unchanged room keeps its cells that are still free
        out = np.where(lock, old_ids[aligned], out)
    return out.astype(np.uint16)
