"""Voronoi room segmentation (Bormann et al. 2016, after Thrun 1998).

1. The generalised Voronoi graph of the free space is approximated by its skeleton
   (scikit-image), pruned of short side branches.
2. *Critical points* are skeleton cells (away from junctions) whose clearance is the
   smallest within ``neighbourhood`` metres along the skeleton: the narrowest spots of
   passages.
   Critical points closer than ``min_critical_distance`` times their clearance to a narrower
   one are dropped.
3. Each critical point is joined by a *critical line* to its two nearest obstacle cells on
   opposite sides (its basis points). The lines are cut out of the free space and the parts
   left are the room candidates, which grow back over the lines (a wavefront).
4. Merging, as in the reference implementation: parts smaller than ``room_area_min`` join
   the neighbour they touch most, and a part that shares more than ``shared_border`` of its
   border with one neighbour joins it.
"""

from __future__ import annotations

import math

import cv2
import numpy as np

from ._common import _K3, adjacency, cells, cells2, clearance, components, finish, grow, merge_small, relabel


def _neighbours(mask: np.ndarray) -> np.ndarray:
    """Number of 8-neighbours of each cell that are in ``mask``."""
    k = np.ones((3, 3), np.float32)
    k[1, 1] = 0
    return cv2.filter2D(mask.astype(np.float32), -1, k, borderType=cv2.BORDER_CONSTANT).astype(np.int32)


def skeleton(free: np.ndarray, prune_cells: int) -> np.ndarray:
    """The pruned skeleton of ``free``: side branches of at most ``prune_cells`` cells removed."""
    from skimage.morphology import skeletonize

    skel = skeletonize(free)
    for _ in range(prune_cells):
        ends = skel & (_neighbours(skel) <= 1)
        if not ends.any():
            break
        skel = skel & ~ends
    return skel


def critical_points(skel: np.ndarray, dist: np.ndarray, radius_cells: float, spacing: float) -> list[tuple[int, int]]:
    """Skeleton cells ``(row, col)`` of locally smallest clearance (see module docstring)."""
    junction = skel & (_neighbours(skel) >= 3)
    near_junction = cv2.dilate(junction.astype(np.uint8), _K3).astype(bool)
    big = np.float32(1e9)
    values = np.where(skel, dist, big).astype(np.float32)
    # the smallest clearance within radius_cells steps *along the skeleton*: a min-filter
    # that only spreads through skeleton cells, one step per round
    local_min = values.copy()
    for _ in range(max(1, round(radius_cells))):
        local_min = np.where(skel, np.minimum(local_min, cv2.erode(local_min, _K3)), big)
    cand = skel & ~near_junction & (values <= local_min + 1e-3) & (dist >= 1.0)
    n, comp, _ = components(cand)
    if n <= 1:
        return []
    rows, cols = np.nonzero(cand)
    ids = comp[rows, cols]
    order = np.argsort(ids, kind="stable")
    rows, cols, ids = rows[order], cols[order], ids[order]
    starts = np.searchsorted(ids, np.arange(1, n))
    stops = np.searchsorted(ids, np.arange(1, n), side="right")
    points = []
    for s, e in zip(starts.tolist(), stops.tolist(), strict=True):
        mid = s + (e - s) // 2  # one cell per plateau, in its middle
        points.append((int(rows[mid]), int(cols[mid])))
    points.sort(key=lambda p: float(dist[p]))
    kept: list[tuple[int, int]] = []
    for p in points:
        dp = float(dist[p])
        if all(math.hypot(p[0] - q[0], p[1] - q[1]) > spacing * max(dp, float(dist[q])) for q in kept):
            kept.append(p)
    return kept


def _basis_points(obstacle: np.ndarray, p: tuple[int, int], d: float) -> tuple[tuple[int, int], tuple[int, int]] | None:
    """The nearest obstacle cell to ``p`` and the nearest one on the opposite side."""
    h, w = obstacle.shape
    k = math.ceil(d * 1.6) + 2
    r0, r1, c0, c1 = max(0, p[0] - k), min(h, p[0] + k + 1), max(0, p[1] - k), min(w, p[1] + k + 1)
    rr, cc = np.nonzero(obstacle[r0:r1, c0:c1])
    if len(rr) < 2:
        return None
    dr, dc = rr + r0 - p[0], cc + c0 - p[1]
    d2 = dr * dr + dc * dc
    i = int(np.argmin(d2))
    a = np.array([dr[i], dc[i]], float)
    a /= max(np.linalg.norm(a), 1e-9)
    opposite = (dr * a[0] + dc * a[1]) < -0.5 * np.sqrt(d2)  # more than 120 degrees away
    if not opposite.any():
        return None
    j = int(np.flatnonzero(opposite)[np.argmin(d2[opposite])])
    return (int(rr[i] + r0), int(cc[i] + c0)), (int(rr[j] + r0), int(cc[j] + c0))


def _shared_border_merge(labels: np.ndarray, fraction: float) -> np.ndarray:
    """Merge a segment into a neighbour with which it shares more than ``fraction`` of its
    border (4-neighbour cell faces to other cells), repeatedly, largest share first."""
    while True:
        top = int(labels.max(initial=0))
        if top == 0:
            return labels
        border = np.zeros(top + 1, np.int64)
        for near, far in ((labels[:, :-1], labels[:, 1:]), (labels[:-1, :], labels[1:, :])):
            m = near != far
            border += (np.bincount(near[m].ravel(), minlength=top + 1)
                       + np.bincount(far[m].ravel(), minlength=top + 1))
        best = None
        for (a, b), c in adjacency(labels).items():
            share = c / max(1, min(border[a], border[b]))
            if share > fraction and (best is None or share > best[0]):
                best = (share, a, b)
        if best is None:
            return labels
        _, a, b = best
        labels = relabel(np.where(labels == a, b, labels))


def segment(free: np.ndarray, resolution: float, *, room_area_min: float = 1.53, neighbourhood: float = 1.5,
            min_critical_distance: float = 1.6, prune_length: float = 0.5, shared_border: float = 0.4,
            speck_area: float = 0.25) -> np.ndarray:
    """Room labels (int32, 0 = no room) of the boolean ``(row, col)`` mask ``free``.

    Parameters
    ----------
    free : (H, W) bool array
        Free cells.
    resolution : float
        Cell size in metres.
    room_area_min : float
        Parts smaller than this (m²) merge into a neighbour.
    neighbourhood : float
        Radius (m) within which a critical point has the smallest clearance on the skeleton.
    min_critical_distance : float
        Critical points closer to a narrower one than this many times their clearance are dropped.
    prune_length : float
        Skeleton side branches up to this length (m) are pruned first.
    shared_border : float
        A part sharing more than this fraction of its border with a neighbour joins it.
    speck_area : float
        Free components of at most this area (m²) with no seed are noise and stay 0.
    """
    dist = clearance(free)
    skel = skeleton(free, max(1, round(cells(prune_length, resolution))))
    points = critical_points(skel, dist, cells(neighbourhood, resolution), min_critical_distance)
    cut = free.copy()
    obstacle = ~free
    lines = np.zeros(free.shape, np.uint8)
    for p in points:
        basis = _basis_points(obstacle, p, float(dist[p]))
        if basis is None:
            continue
        (r1, c1), (r2, c2) = basis
        cv2.line(lines, (c1, r1), (c2, r2), 1, thickness=1, lineType=cv2.LINE_8)
    cut &= lines == 0
    _, parts, _ = components(cut, connectivity=4)
    labels = grow(parts, free)
    labels = merge_small(labels, cells2(room_area_min, resolution))
    labels = _shared_border_merge(relabel(labels), shared_border)
    return finish(labels, free, resolution, speck_area=speck_area)
