"""Metric paths: line of sight, field tracing and polyline simplification on the costmap.

Paths are made of walkable cells (cost < 253, the robot's centre clear of every obstacle by
its radius), so a polyline that stays within half a cell of them cannot reach a lethal cell
as long as the robot radius exceeds that half cell.
"""

from __future__ import annotations

import itertools
import math

import numpy as np

from ..geodesic import trace
from ..grid import Costmap
from .precompute import RoomField, simplify_polyline


def line_of_sight(costmap: Costmap, p: tuple[float, float], q: tuple[float, float]) -> bool:
    """Whether the straight segment p-q (map frame, m) stays on walkable cells, sampled
    every half cell."""
    return bool(lines_of_sight(costmap, p, np.array([q]))[0])


def lines_of_sight(costmap: Costmap, p: tuple[float, float], qs: np.ndarray) -> np.ndarray:
    """Whether each straight segment from ``p`` to a point of ``qs`` (``(n, 2)``, map frame,
    m) stays on walkable cells, sampled every half cell; one vectorised pass."""
    qs = np.asarray(qs, dtype=float).reshape(-1, 2)
    res, h = costmap.resolution, costmap.height
    # continuous (row, col) cell coordinates of the ends
    u0, v0 = costmap.world_to_grid_metres(p[0], p[1])
    u, v = costmap.world_to_grid_metres(qs[:, 0], qs[:, 1])
    r0, c0 = h - float(v0) / res - 0.5, float(u0) / res - 0.5
    r1, c1 = h - v / res - 0.5, u / res - 0.5
    counts = (2 * np.maximum(np.abs(r1 - r0), np.abs(c1 - c0))).astype(np.int64) + 2
    seg = np.repeat(np.arange(len(qs)), counts)
    starts = np.cumsum(counts) - counts
    t = (np.arange(counts.sum()) - starts[seg]) / (counts[seg] - 1)
    rows = np.rint(r0 + t * (r1[seg] - r0)).astype(np.int64)
    cols = np.rint(c0 + t * (c1[seg] - c0)).astype(np.int64)
    inside = (rows >= 0) & (cols >= 0) & (rows < h) & (cols < costmap.width)
    ok = np.zeros(len(seg), bool)
    ok[inside] = costmap.data[rows[inside], cols[inside]] < 253
    return np.minimum.reduceat(ok, starts).astype(bool)


def octile(p: tuple[float, float], q: tuple[float, float]) -> float:
    """Length (m) of the shortest 8-connected move between two points in open space."""
    dx, dy = abs(p[0] - q[0]), abs(p[1] - q[1])
    return max(dx, dy) + (math.sqrt(2.0) - 1.0) * min(dx, dy)


def traced_cells(rf: RoomField, row: int, node: int, *, costmap: Costmap | None = None,
                 sees: tuple[float, float] | None = None) -> np.ndarray:
    """Global ``(row, col)`` cells from ``node`` back to the seeds of source ``row``; with
    ``costmap`` and ``sees`` it stops early at a cell with a line of sight to that point
    (the rest of the way is then a straight step)."""
    r0, c0 = rf.space.window[0].start, rf.space.window[1].start
    cells = rf.space.graph.cells
    stop = None
    if costmap is not None and sees is not None:
        u, v = costmap.world_to_grid_metres(*sees)  # the point in continuous (row, col) cells
        target = (costmap.height - v / costmap.resolution - 0.5, u / costmap.resolution - 0.5)
        data = costmap.data

        def stop(n: int) -> bool:
            rr, cc = cells[n, 0] + r0, cells[n, 1] + c0
            k = 2 * int(max(abs(target[0] - rr), abs(target[1] - cc))) + 2
            t = np.linspace(0.0, 1.0, k)
            lr = np.rint(rr + t * (target[0] - rr)).astype(np.intp)
            lc = np.rint(cc + t * (target[1] - cc)).astype(np.intp)
            return bool((data[lr, lc] < 253).all())
    return cells[trace(rf.pred[row], node, stop=stop)] + [r0, c0]


def cells_to_points(costmap: Costmap, cells: np.ndarray) -> np.ndarray:
    x, y = costmap.cell_to_world(cells[:, 0], cells[:, 1])
    return np.stack([x, y], axis=1)


def simplify(costmap: Costmap, points: np.ndarray, *, keep: np.ndarray | None = None) -> np.ndarray:
    """Douglas-Peucker simplification (:func:`~.precompute.simplify_polyline`) of each run
    between the points flagged in ``keep`` (door centres); start and end always stay."""
    if len(points) <= 2:
        return points
    if keep is None:
        keep = np.zeros(len(points), bool)
    keep = keep.copy()
    keep[0] = keep[-1] = True
    cut = np.flatnonzero(keep)
    out = [points[:1]]
    for a, b in itertools.pairwise(cut):
        out.append(simplify_polyline(points[a:b + 1], costmap)[1:])
    result = np.concatenate(out)
    step = np.r_[True, np.any(np.abs(np.diff(result, axis=0)) > 1e-9, axis=1)]
    return result[step]


def polyline_length(points: np.ndarray) -> float:
    if len(points) < 2:
        return 0.0
    return float(np.hypot(*np.diff(points, axis=0).T).sum())
