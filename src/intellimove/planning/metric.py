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
    res = costmap.resolution
    n = int(math.dist(p, q) / (0.5 * res)) + 2
    t = np.linspace(0.0, 1.0, n)
    x = p[0] + t * (q[0] - p[0])
    y = p[1] + t * (q[1] - p[1])
    rows, cols = costmap.world_to_cell(x, y)
    if rows.min() < 0 or cols.min() < 0 or rows.max() >= costmap.height or cols.max() >= costmap.width:
        return False
    return bool((costmap.data[rows, cols] < 253).all())


def lines_of_sight(costmap: Costmap, p: tuple[float, float], qs: np.ndarray) -> np.ndarray:
    """:func:`line_of_sight` from ``p`` to each point of ``qs`` (``(n, 2)``, m) in one pass."""
    res = costmap.resolution
    qs = np.asarray(qs, dtype=float).reshape(-1, 2)
    lengths = np.hypot(qs[:, 0] - p[0], qs[:, 1] - p[1])
    counts = (lengths / (0.5 * res)).astype(np.int64) + 2
    seg = np.repeat(np.arange(len(qs)), counts)
    starts = np.cumsum(counts) - counts
    t = (np.arange(counts.sum()) - starts[seg]) / (counts[seg] - 1)
    x = p[0] + t * (qs[seg, 0] - p[0])
    y = p[1] + t * (qs[seg, 1] - p[1])
    rows, cols = costmap.world_to_cell(x, y)
    inside = (rows >= 0) & (cols >= 0) & (rows < costmap.height) & (cols < costmap.width)
    ok = np.zeros(len(seg), bool)
    ok[inside] = costmap.data[rows[inside], cols[inside]] < 253
    return np.minimum.reduceat(ok, starts).astype(bool)


def octile(p: tuple[float, float], q: tuple[float, float]) -> float:
    """Length (m) of the shortest 8-connected move between two points in open space."""
    dx, dy = abs(p[0] - q[0]), abs(p[1] - q[1])
    return max(dx, dy) + (math.sqrt(2.0) - 1.0) * min(dx, dy)


def traced_cells(rf: RoomField, row: int, node: int) -> np.ndarray:
    """Global ``(row, col)`` cells from ``node`` back to the seeds of source ``row``."""
    nodes = trace(rf.pred[row], node)
    cells = rf.space.graph.cells[nodes]
    return cells + [rf.space.window[0].start, rf.space.window[1].start]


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
