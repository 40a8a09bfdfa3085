"""Shared steps of the room-segmentation methods.

Everything here works on ``(row, col)`` images: a boolean ``free`` mask and ``int32`` label
images (0 = no room). Lengths given to these helpers are in cells; the public methods
convert their metre / square-metre parameters with :func:`cells` and :func:`cells2`.
"""

from __future__ import annotations

import math

import cv2
import numpy as np

from ..core.grid import distance_to_zero

_K3 = np.ones((3, 3), np.uint8)
_CROSS = cv2.getStructuringElement(cv2.MORPH_CROSS, (3, 3))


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
    return distance_to_zero(free, border_is_zero=True)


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
    if present[1:].all():  # already 1..N
        return labels.copy()
    lut = np.zeros(top + 1, np.int32)
    lut[present] = np.arange(1, int(present.sum()) + 1, dtype=np.int32)
    return lut[labels]


def grow(labels: np.ndarray, free: np.ndarray, max_steps: int | None = None, *,
         connectivity: int = 4) -> np.ndarray:
    """Grow the seed ``labels`` over the ``free`` cells they can reach: a wavefront that
    advances one cell per step (to 4-neighbours, so it never slips between diagonal wall
    cells; or to 8-neighbours), up to ``max_steps`` steps (default: until it stops). Where
    two fronts meet decides the boundary; free cells no seed reaches stay 0.

    A breadth-first search from the seeds' border: each step touches only the cells next to
    the last front, so the whole growth costs time in proportion to the cells it labels.
    """
    h, w = free.shape
    stride = w + 2
    flat = np.zeros((h + 2) * stride, np.int32)  # padded by one cell: neighbours never leave it
    view = flat.reshape(h + 2, stride)
    view[1:-1, 1:-1] = np.where(free, labels, 0)
    open_ = np.zeros_like(flat, dtype=bool)
    open_.reshape(h + 2, stride)[1:-1, 1:-1] = free & (view[1:-1, 1:-1] == 0)
    offsets: tuple[int, ...] = (-1, 1, -stride, stride)
    if connectivity == 8:
        offsets += (-stride - 1, -stride + 1, stride - 1, stride + 1)
    # the front: labelled cells with an open neighbour
    seeded = view > 0
    near_open = np.zeros_like(seeded)
    o2 = open_.reshape(h + 2, stride)
    near_open[1:-1, 1:-1] = o2[:-2, 1:-1] | o2[2:, 1:-1] | o2[1:-1, :-2] | o2[1:-1, 2:]
    if connectivity == 8:
        near_open[1:-1, 1:-1] |= o2[:-2, :-2] | o2[:-2, 2:] | o2[2:, :-2] | o2[2:, 2:]
    front = np.flatnonzero((seeded & near_open).ravel())
    steps = 0
    while len(front) and (max_steps is None or steps < max_steps):
        value = flat[front]
        parts = []
        for o in offsets:  # a cell two front cells reach takes the first one's label
            cand = front + o
            ok = open_[cand]
            cell = cand[ok]
            flat[cell] = value[ok]
            open_[cell] = False
            parts.append(cell)
        front = np.concatenate(parts)
        steps += 1
    return view[1:-1, 1:-1].copy()


def label_unreached(labels: np.ndarray, free: np.ndarray, speck_cells: float) -> np.ndarray:
    """Complete ``labels`` over ``free``: free cells that touch a room only diagonally join
    it, and every free component that holds no label gets a new label of its own, unless it
    is a speck of at most ``speck_cells`` cells (sensor noise: left 0)."""
    out = labels.astype(np.int32, copy=True)
    if not (free & (out == 0)).any():
        return out
    out = grow(out, free, connectivity=8)
    todo = free & (out == 0)
    if not todo.any():
        return out
    n, comp, area = components(todo)
    lut = np.zeros(n, np.int32)
    big = np.flatnonzero(area > speck_cells)
    big = big[big > 0]
    top = int(out.max(initial=0))
    lut[big] = np.arange(top + 1, top + 1 + len(big), dtype=np.int32)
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


def finish(labels: np.ndarray, free: np.ndarray, resolution: float, *, speck_area: float) -> np.ndarray:
    """Grow seeds over the free space (wavefront), label seedless free components (except
    specks of at most ``speck_area`` m²) and renumber 1..N."""
    out = grow(labels, free)
    out = label_unreached(out, free, cells2(speck_area, resolution))
    return relabel(out)


def disk(radius_cells: float) -> np.ndarray:
    """A disk structuring element of the given radius in cells."""
    r = max(0, math.floor(radius_cells))
    return cv2.getStructuringElement(cv2.MORPH_ELLIPSE, (2 * r + 1, 2 * r + 1))
