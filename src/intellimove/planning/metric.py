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
from ..grid import COST_INSCRIBED, Costmap
from .precompute import RoomField, simplify_polyline


def _grid_point(costmap: Costmap, p: tuple[float, float]) -> tuple[float, float]:
    """Continuous ``(row, col)`` cell coordinates of map point ``p`` (m): a cell's centre
    is at whole numbers."""
    ox, oy, yaw = costmap.origin
    u, v = p[0] - ox, p[1] - oy
    if yaw != 0.0:
        c, s = math.cos(yaw), math.sin(yaw)
        u, v = c * u + s * v, -s * u + c * v
    return costmap.height - v / costmap.resolution - 0.5, u / costmap.resolution - 0.5


def line_of_sight(costmap: Costmap, p: tuple[float, float], q: tuple[float, float]) -> bool:
    """Whether the straight segment p-q (map frame, m) stays on walkable cells, sampled
    every half cell (what :func:`lines_of_sight` answers for one segment, with less
    overhead)."""
    return _sight(costmap, _grid_point(costmap, p), _grid_point(costmap, q))


def _sight(costmap: Costmap, a: tuple[float, float], b: tuple[float, float]) -> bool:
    """:func:`line_of_sight` between continuous ``(row, col)`` cell coordinates."""
    n = int(2 * max(abs(b[0] - a[0]), abs(b[1] - a[1]))) + 2
    t = np.arange(n) / (n - 1)
    rows = np.rint(a[0] + t * (b[0] - a[0])).astype(np.intp)
    cols = np.rint(a[1] + t * (b[1] - a[1])).astype(np.intp)
    h, w = costmap.data.shape
    # rounding is monotone: the samples stay inside the grid when both ends do
    if min(rows[0], rows[-1], cols[0], cols[-1]) < 0 or max(rows[0], rows[-1]) >= h or max(cols[0], cols[-1]) >= w:
        return False
    return bool((costmap.data[rows, cols] < COST_INSCRIBED).all())


def lines_of_sight(costmap: Costmap, p: tuple[float, float], qs: np.ndarray) -> np.ndarray:
    """Whether each straight segment from ``p`` to a point of ``qs`` (``(n, 2)``, map frame,
    m) stays on walkable cells, sampled every half cell; one vectorised pass."""
    qs = np.asarray(qs, dtype=float).reshape(-1, 2)
    if len(qs) == 0:
        return np.zeros(0, bool)
    r0, c0 = _grid_point(costmap, p)
    u, v = costmap.world_to_grid_metres(qs[:, 0], qs[:, 1])
    h, w = costmap.data.shape
    r1, c1 = h - v / costmap.resolution - 0.5, u / costmap.resolution - 0.5
    counts = (2 * np.maximum(np.abs(r1 - r0), np.abs(c1 - c0))).astype(np.int64) + 2
    starts = np.cumsum(counts) - counts
    seg = np.repeat(np.arange(len(qs)), counts)
    t = (np.arange(len(seg)) - starts[seg]) / (counts - 1)[seg]
    rows = np.rint(r0 + t * (r1 - r0)[seg]).astype(np.intp)
    cols = np.rint(c0 + t * (c1 - c0)[seg]).astype(np.intp)
    inside = (rows >= 0) & (cols >= 0) & (rows < h) & (cols < w)
    ok = np.zeros(len(seg), bool)
    ok[inside] = costmap.data[rows[inside], cols[inside]] < COST_INSCRIBED
    return np.minimum.reduceat(ok, starts)


def octile(p: tuple[float, float], q: tuple[float, float]) -> float:
    """Length (m) of the shortest 8-connected move between two points in open space."""
    dx, dy = abs(p[0] - q[0]), abs(p[1] - q[1])
    return max(dx, dy) + (math.sqrt(2.0) - 1.0) * min(dx, dy)


def traced_cells(rf: RoomField, row: int, node: int, *, costmap: Costmap | None = None,
                 sees: tuple[float, float] | None = None) -> np.ndarray:
    """Global ``(row, col)`` cells from ``node`` back to the seeds of source ``row``, every
    :func:`~.precompute.path_stride`-th cell (then each of the last few); with ``costmap``
    and ``sees`` it stops early at a cell with a line of sight to that map point (the rest
    of the way is then a straight step)."""
    r0, c0 = rf.space.window[0].start, rf.space.window[1].start
    cells = rf.space.graph.cells
    stop = None
    if costmap is not None and sees is not None:
        target = _grid_point(costmap, sees)

        def stop(n: int) -> bool:
            r, c = cells[n].tolist()
            return _sight(costmap, (r + r0, c + c0), target)
    return cells[trace(rf.pred[row], node, jump=rf.jump[row], stop=stop, first=8)] + [r0, c0]


def cells_to_points(costmap: Costmap, cells: np.ndarray) -> np.ndarray:
    x, y = costmap.cell_to_world(cells[:, 0], cells[:, 1])
    return np.stack([x, y], axis=1)


def simplify(costmap: Costmap, points: np.ndarray, *, keep: np.ndarray | None = None) -> np.ndarray:
    """Douglas-Peucker simplification (:func:`~.precompute.simplify_polyline`) of each run
    between the points flagged in ``keep`` (door crossing points); start and end always stay."""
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
    moved = np.ones(len(result), bool)  # drop repeated points (a run ending where the next starts)
    moved[1:] = np.abs(np.diff(result, axis=0)).max(axis=1) > 1e-9
    return result[moved]


def polyline_length(points: np.ndarray) -> float:
    if len(points) < 2:
        return 0.0
    return float(np.hypot(*np.diff(points, axis=0).T).sum())
