"""Shared steps of the room-segmentation methods.

Everything here works on ``(row, col)`` images: a boolean ``free`` mask and ``int32`` label
images (0 = no room). Lengths given to these helpers are in cells; the public methods
convert their metre / square-metre parameters with :func:`cells` and :func:`cells2`.
"""

from __future__ import annotations

import math

import cv2
import numpy as np

_K3 = np.ones((3, 3), np.uint8)


def cells(metres: float, resolution: float) -> float:
    """A length in metres as a (fractional) number of cells."""
    return metres / resolution


def cells2(square_metres: float, resolution: float) -> float:
    """An area in square metres as a (fractional) number of cells."""
    return square_metres / (resolution * resolution)


def clearance(free: np.ndarray) -> np.ndarray:
    """Euclidean distance (cells, float32) from each free cell to the nearest non-free cell.

    Cells outside the image count as non-free, so a map with no wall at its edge still has
    finite clearance.
    """
    padded = np.pad(free, 1).astype(np.uint8)
    dist = cv2.distanceTransform(padded, cv2.DIST_L2, cv2.DIST_MASK_PRECISE)
    return dist[1:-1, 1:-1]


def components(mask: np.ndarray, connectivity: int = 8) -> tuple[int, np.ndarray, np.ndarray]:
    """``(count incl. background, int32 labels, areas)`` of the 8- (or 4-) connected parts of ``mask``."""
    n, labels, stats, _ = cv2.connectedComponentsWithStats(mask.astype(np.uint8), connectivity=connectivity,
                                                           ltype=cv2.CV_32S)
    return n, labels, stats[:, cv2.CC_STAT_AREA]


def relabel(labels: np.ndarray) -> np.ndarray:
    """Labels renumbered 1..N in order of their old values (0 stays 0), as int32."""
    labels = labels.astype(np.int32, copy=False)
    top = int(labels.max(initial=0))
    if top == 0:
        return labels.copy()
    present = np.bincount(labels.ravel(), minlength=top + 1) > 0
    present[0] = False
    lut = np.zeros(top + 1, np.int32)
    lut[present] = np.arange(1, int(present.sum()) + 1, dtype=np.int32)
    return lut[labels]


def grow(labels: np.ndarray, free: np.ndarray, dist: np.ndarray | None = None) -> np.ndarray:
    """Grow the seed ``labels`` over the ``free`` cells they can reach (a priority flood).

    Seeds spread through free space only; where two fronts meet decides the boundary. With
    ``dist`` (clearance in cells) the flood runs from high clearance to low (a watershed of
    ``-dist``), so fronts meet at constrictions such as doors; without it, the fronts advance
    evenly (a wavefront). Free cells no seed can reach stay 0.
    """
    h, w = free.shape
    markers = np.zeros((h + 2, w + 2), np.int32)
    seeds = labels.astype(np.int32, copy=False)
    wall = int(seeds.max(initial=0)) + 1
    markers[1:-1, 1:-1] = np.where(free, seeds, wall)
    markers[0, :] = markers[-1, :] = markers[:, 0] = markers[:, -1] = wall
    if dist is None:
        relief = np.zeros((h + 2, w + 2), np.uint8)
    else:
        step = max(float(dist.max(initial=0.0)) / 250.0, 0.5)
        relief = np.full((h + 2, w + 2), 255, np.uint8)
        relief[1:-1, 1:-1] = 250 - np.minimum(dist / step, 250).astype(np.uint8)
    cv2.watershed(cv2.cvtColor(relief, cv2.COLOR_GRAY2BGR), markers)
    out = markers[1:-1, 1:-1]
    out[(out == wall) | ~free] = 0
    # watershed leaves the meeting lines (-1): give each such cell a neighbouring room
    for _ in range(4):
        lines = out < 0
        if not lines.any():
            break
        grown = cv2.dilate(np.where(lines, 0, out).astype(np.float32), _K3).astype(np.int32)
        out[lines] = np.where(grown[lines] > 0, grown[lines], -1)
    out[out < 0] = 0
    return out


def label_unreached(labels: np.ndarray, free: np.ndarray, speck_cells: float) -> np.ndarray:
    """Give every free component that holds no label a new label of its own, unless it is a
    speck of at most ``speck_cells`` cells (sensor noise: left 0)."""
    todo = free & (labels == 0)
    if not todo.any():
        return labels
    n, comp, area = components(todo)
    touched = np.zeros(n, bool)
    # a component next to a labelled cell is a leftover line cell, not a separate space
    near = cv2.dilate((labels > 0).astype(np.uint8), _K3).astype(bool)
    touched[np.unique(comp[near & todo])] = True
    out = labels.copy()
    nxt = int(labels.max(initial=0)) + 1
    lut = np.zeros(n, np.int32)
    for k in range(1, n):
        if not touched[k] and area[k] > speck_cells:
            lut[k] = nxt
            nxt += 1
    out[todo] = lut[comp[todo]]
    return out


def adjacency(labels: np.ndarray) -> dict[tuple[int, int], int]:
    """Number of 4-neighbour contacts between every pair of different labels ``(a < b)``."""
    counts: dict[tuple[int, int], int] = {}
    for a, b in ((labels[:, :-1], labels[:, 1:]), (labels[:-1, :], labels[1:, :])):
        m = (a != b) & (a > 0) & (b > 0)
        if not m.any():
            continue
        x, y = a[m].astype(np.int64), b[m].astype(np.int64)
        lo, hi = np.minimum(x, y), np.maximum(x, y)
        keys, n = np.unique(lo << 32 | hi, return_counts=True)
        for k, c in zip(keys.tolist(), n.tolist(), strict=True):
            pair = (k >> 32, k & 0xFFFFFFFF)
            counts[pair] = counts.get(pair, 0) + c
    return counts


def merge_small(labels: np.ndarray, min_cells: float) -> np.ndarray:
    """Merge every segment smaller than ``min_cells`` into the neighbour it shares the most
    contact with (smallest segments first); segments with no neighbour stay as they are."""
    labels = labels.copy()
    top = int(labels.max(initial=0))
    if top == 0:
        return labels
    area = np.bincount(labels.ravel(), minlength=top + 1).astype(np.int64)
    contact = adjacency(labels)
    nbrs: dict[int, dict[int, int]] = {}
    for (a, b), c in contact.items():
        nbrs.setdefault(a, {})[b] = c
        nbrs.setdefault(b, {})[a] = c
    parent = np.arange(top + 1, dtype=np.int32)
    for s in sorted((k for k in range(1, top + 1) if 0 < area[k] < min_cells), key=lambda k: area[k]):
        if area[s] >= min_cells or s not in nbrs or not nbrs[s]:
            continue
        t = max(nbrs[s].items(), key=lambda kv: (kv[1], area[kv[0]]))[0]
        # fold s into t: areas, contacts, and the relabelling table
        area[t] += area[s]
        area[s] = 0
        parent[parent == s] = t
        for u, c in nbrs.pop(s).items():
            nbrs[u].pop(s, None)
            if u != t:
                nbrs[u][t] = nbrs[u].get(t, 0) + c
                nbrs[t][u] = nbrs[t].get(u, 0) + c
    return parent[labels]


def finish(labels: np.ndarray, free: np.ndarray, resolution: float, *, speck_area: float,
           dist: np.ndarray | None = None) -> np.ndarray:
    """Grow seeds over the free space, label seedless free components (except specks of at
    most ``speck_area`` m²) and renumber 1..N."""
    out = grow(labels, free, dist)
    out = label_unreached(out, free, cells2(speck_area, resolution))
    return relabel(out)


def disk(radius_cells: float) -> np.ndarray:
    """A disk structuring element of the given radius in cells."""
    r = max(0, math.floor(radius_cells))
    return cv2.getStructuringElement(cv2.MORPH_ELLIPSE, (2 * r + 1, 2 * r + 1))
