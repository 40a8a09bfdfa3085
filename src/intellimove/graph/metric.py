"""Metric paths: line of sight, field tracing and polyline simplification on the costmap.

Paths are made of walkable cells (cost < 253: the robot's centre more than its radius from
every obstacle), and every straight piece of a simplified path is checked to touch only such
cells (:func:`segments_clear`): a metric path keeps the whole robot off obstacles, not only
its centre.
"""

from __future__ import annotations

import math
from typing import TYPE_CHECKING

import cv2
import numpy as np

from ..core.geodesic import trace_steps
from ..core.grid import COST_INSCRIBED, Costmap

if TYPE_CHECKING:
    from .navgraph import RoomField


def grid_point(costmap: Costmap, p: tuple[float, float]) -> tuple[float, float]:
    """Continuous ``(row, col)`` cell coordinates of map point ``p`` (m): a cell's centre
    is at whole numbers."""
    r, c = _cells(costmap, *costmap.world_to_grid_metres(p[0], p[1]))
    return float(r), float(c)


def _grid_points(costmap: Costmap, points: np.ndarray) -> np.ndarray:
    """:func:`grid_point` of map points ``(n, 2)`` (m)."""
    return np.stack(_cells(costmap, *costmap.world_to_grid_metres(points[:, 0], points[:, 1])), axis=1)


def _cells(costmap: Costmap, u, v):
    """Grid-axis metres (:meth:`~intellimove.core.grid.Costmap.world_to_grid_metres`) to
    continuous ``(row, col)``."""
    return costmap.height - v / costmap.resolution - 0.5, u / costmap.resolution - 0.5


def line_of_sight(costmap: Costmap, p: tuple[float, float], q: tuple[float, float]) -> bool:
    """Whether the straight segment p-q (map frame, m) touches only walkable cells
    (:func:`segments_clear`)."""
    return _sight(costmap, grid_point(costmap, p), grid_point(costmap, q))


def _sight(costmap: Costmap, a: tuple[float, float], b: tuple[float, float]) -> bool:
    """:func:`segments_clear` of one segment between continuous ``(row, col)`` cell
    coordinates, with scalar set-up (a plan asks this often)."""
    h, w = costmap.data.shape
    if min(a[0], b[0], a[1], b[1]) + 0.25 < 0 or max(a[0], b[0]) + 0.75 >= h or max(a[1], b[1]) + 0.75 >= w:
        return False
    data = costmap.data
    n = int(2.0 * max(abs(b[0] - a[0]), abs(b[1] - a[1]))) + 2
    if n > 32:  # a long one: first a quick look at the cells under every 4th sample (blocked
        # ones mostly cross walls, inflated to several cells), which the segment touches too
        m = n // 4 + 2
        t = np.arange(m) / (m - 1)
        if (data[(a[0] + 0.5 + t * (b[0] - a[0])).astype(np.intp),
                 (a[1] + 0.5 + t * (b[1] - a[1])).astype(np.intp)] >= COST_INSCRIBED).any():
            return False
    t = np.arange(n) / (n - 1)
    rows = a[0] + 0.25 + t * (b[0] - a[0])
    cols = a[1] + 0.25 + t * (b[1] - a[1])
    r_lo, c_lo = rows.astype(np.intp), cols.astype(np.intp)  # truncation is floor here: both >= 0
    r_hi, c_hi = (rows + 0.5).astype(np.intp), (cols + 0.5).astype(np.intp)
    worst = np.maximum(np.maximum(data[r_lo, c_lo], data[r_lo, c_hi]), np.maximum(data[r_hi, c_lo], data[r_hi, c_hi]))
    return bool(worst.max() < COST_INSCRIBED)


def first_in_sight(costmap: Costmap, p: tuple[float, float], qs: np.ndarray) -> int | None:
    """Index of the first point of ``qs`` (``(n, 2)``, map frame, m) whose straight segment
    from ``p`` touches only walkable cells, or ``None``; checked in order, one at a time (most
    blocked ones fail the quick look of :func:`_sight`)."""
    a = grid_point(costmap, p)
    for i, b in enumerate(_grid_points(costmap, np.asarray(qs, dtype=float).reshape(-1, 2)).tolist()):
        if _sight(costmap, a, b):
            return i
    return None


def segments_clear(data: np.ndarray, a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """For each segment ``a[i]``-``b[i]`` (``(n, 2)`` continuous ``(row, col)`` cell
    coordinates, a cell's centre at whole numbers): whether every cell it touches has a cost
    below :data:`~intellimove.core.grid.COST_INSCRIBED` -- so the robot's centre, anywhere on it,
    is more than the robot radius from every obstacle.

    Samples at most half a cell apart along each axis leave every point of the segment within
    a quarter cell of one, so the cells within a quarter cell of the samples (up to four per
    sample) hold every cell the segment touches: conservative (a cell the segment passes
    within a quarter cell of also counts), never blind."""
    if len(a) == 0:
        return np.zeros(0, bool)
    d = b - a
    counts = (2.0 * np.abs(d).max(axis=1)).astype(np.intp) + 2  # samples per segment
    seg = np.repeat(np.arange(len(a)), counts)
    ends = np.cumsum(counts)
    t = (np.arange(ends[-1]) - (ends - counts)[seg]) / (counts - 1)[seg]
    pts = a[seg] + t[:, None] * d[seg] + 0.25
    h, w = data.shape
    # samples lie between the ends: a segment leaves the grid only if an end does
    outside = ((np.minimum(a, b) + 0.25 < 0).any(axis=1) | (np.maximum(a, b) + 0.75 >= [h, w]).any(axis=1))
    if outside.any():
        pts = np.clip(pts, 0.0, [h - 0.500001, w - 0.500001])  # leaves the samples of segments inside alone
    lo = pts.astype(np.intp)  # cell (i, j) covers [i - 0.5, i + 0.5) x [j - 0.5, j + 0.5); pts >= 0
    hi = (pts + 0.5).astype(np.intp)
    flat = data.ravel()
    rl, rh = lo[:, 0] * w, hi[:, 0] * w
    worst = np.maximum(np.maximum(flat.take(rl + lo[:, 1]), flat.take(rl + hi[:, 1])),
                       np.maximum(flat.take(rh + lo[:, 1]), flat.take(rh + hi[:, 1])))
    return ~outside & (np.maximum.reduceat(worst, ends - counts) < COST_INSCRIBED)


def octile(p: tuple[float, float], q: tuple[float, float]) -> float:
    """Length (m) of the shortest 8-connected move between two points in open space."""
    dx, dy = abs(p[0] - q[0]), abs(p[1] - q[1])
    return max(dx, dy) + (math.sqrt(2.0) - 1.0) * min(dx, dy)


def traced_cells(rf: RoomField, row: int, node: int, *, costmap: Costmap | None = None,
                 sees: tuple[float, float] | None = None) -> np.ndarray:
    """Global ``(row, col)`` cells from ``node`` back to the seeds of source ``row`` (in open
    space only every few: the skips of :func:`~intellimove.core.geodesic.trace_steps`); with
    ``costmap`` and ``sees`` it stops early at a cell with a line of sight to that map point
    (the rest of the way is then a straight step)."""
    r0, c0 = rf.space.window[0].start, rf.space.window[1].start
    cells = rf.space.graph.cells
    stop = None
    if costmap is not None and sees is not None:
        target = grid_point(costmap, sees)

        def stop(n: int) -> bool:
            r, c = cells[n].tolist()
            return _sight(costmap, (r + r0, c + c0), target)
    return cells[trace_steps(rf.step[row], node, open_=rf.open, stop=stop, first=8)] + [r0, c0]


def simplify(costmap: Costmap, points: np.ndarray) -> np.ndarray:
    """Douglas-Peucker simplification (:func:`simplify_polyline`) of a polyline in continuous
    ``(row, col)`` cell coordinates, ends kept; then every segment that touches a cell within
    the robot radius of an obstacle is split again at the point of the input farthest from it
    (:func:`segments_clear`), until none does or the input has no point between its ends."""
    if len(points) <= 2:
        return points
    kept = _kept(points, simplify_polyline(points, costmap))
    moved = np.ones(len(kept), bool)  # no repeated points (where two pieces of a path meet)
    moved[1:] = np.abs(np.diff(points[kept], axis=0)).max(axis=1) > 1e-9
    return points[_split_blocked(costmap, points, kept[moved])]


def _kept(run: np.ndarray, simplified: np.ndarray) -> np.ndarray:
    """Indices into ``run`` of the points of ``simplified`` (float32 copies of some of them,
    in order, as the simplification returns them); a point that occurs twice in ``run`` is
    kept at both places."""
    keys = np.ascontiguousarray(run, dtype=np.float32).view(np.int64).ravel()
    wanted = np.ascontiguousarray(simplified, dtype=np.float32).view(np.int64).ravel()
    if len(keys) * len(wanted) <= 1 << 16:
        out = np.flatnonzero((keys[:, None] == wanted[None, :]).any(axis=1))
    else:  # the same, without a len(run) x len(simplified) table
        out = np.flatnonzero(np.isin(keys, wanted))
    if len(out) == 0 or out[0] != 0:
        out = np.r_[0, out]
    return out if out[-1] == len(run) - 1 else np.r_[out, len(run) - 1]


def _split_blocked(costmap: Costmap, points: np.ndarray, kept: np.ndarray) -> np.ndarray:
    """``kept`` (increasing indices into ``points``) with more indices where a segment
    between consecutive ones is not clear: the farthest point between its ends, again (only
    the new segments are checked again)."""
    a, b = kept[:-1], kept[1:]
    while True:
        long = b - a > 1  # steps between neighbouring points are clear by construction: grid
        # moves, skips in open space, straight steps to crossing points from seeds in sight,
        # pieces between doors simplified (and checked) at build time
        a, b = a[long], b[long]
        if len(a) == 1:  # the common case: one segment, checked with scalar set-up (same answer)
            pa, pb = points[a[0]].tolist(), points[b[0]].tolist()
            bad = np.array([not _sight(costmap, (pa[0], pa[1]), (pb[0], pb[1]))])
        else:
            bad = ~segments_clear(costmap.data, points[a], points[b])
        if not bad.any():
            return kept
        a, b = a[bad], b[bad]
        mid = np.array([_farthest(points, int(i), int(j)) for i, j in zip(a, b, strict=True)], dtype=kept.dtype)
        kept = np.union1d(kept, mid)
        a, b = np.concatenate([a, mid]), np.concatenate([mid, b])


def _farthest(points: np.ndarray, i: int, j: int) -> int:
    """Index of the point strictly between ``i`` and ``j`` farthest from the chord i-j."""
    p, q = points[i], points[j]
    mid = points[i + 1:j]
    d = q - p
    norm = math.hypot(*d)
    off = np.abs(d[0] * (mid[:, 1] - p[1]) - d[1] * (mid[:, 0] - p[0])) / norm if norm > 0 else \
        np.hypot(*(mid - p).T)
    return i + 1 + int(np.argmax(off))


def simplify_polyline(points: np.ndarray, costmap: Costmap) -> np.ndarray:
    """Douglas-Peucker within half a cell (or half the robot radius, if smaller) of a polyline
    in cell coordinates, ends kept."""
    if len(points) <= 2:
        return points
    eps = min(0.45, 0.5 * costmap.robot_radius / costmap.resolution)
    if eps <= 0:
        return points
    out = cv2.approxPolyDP(points.astype(np.float32).reshape(-1, 1, 2), eps, closed=False).reshape(-1, 2)
    out = out.astype(np.float64)
    out[0], out[-1] = points[0], points[-1]  # exact ends (crossing points), not float32 copies
    return out


def polyline_length(points: np.ndarray) -> float:
    if len(points) < 2:
        return 0.0
    return float(np.hypot(*np.diff(points, axis=0).T).sum())
