"""Geodesic (shortest walkable) distances on a grid, in metres.

Moves are 8-connected between cell centres: straight steps cost one cell size, diagonal
steps sqrt(2) cell sizes, and a diagonal step is allowed only when both cells it passes
between are walkable too (no squeezing between two obstacle corners). Search runs on the
cells of a boolean mask through :mod:`scipy.sparse.csgraph`.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass

import numpy as np
from scipy.sparse import csr_matrix
from scipy.sparse.csgraph import dijkstra

from .errors import MapValueError

_SQRT2 = math.sqrt(2.0)
#: csgraph treats stored zeros as missing edges; seeds at distance 0 get this instead.
_EPS = 1e-9


@dataclass(frozen=True, eq=False)
class RegionGraph:
    """The 8-connected move graph over the ``True`` cells of a mask.

    ``index[row, col]`` is the node number of a cell, -1 off the mask; ``cells`` is the
    ``(N, 2)`` array of ``(row, col)`` per node; ``matrix`` holds one extra row/column per
    virtual source (see :func:`distance_fields`).
    """

    mask: np.ndarray
    index: np.ndarray
    cells: np.ndarray
    edges: tuple[np.ndarray, np.ndarray, np.ndarray]
    resolution: float

    @property
    def n(self) -> int:
        return len(self.cells)


def region_graph(mask: np.ndarray, resolution: float) -> RegionGraph:
    """Build the move graph of ``mask`` (2D bool, ``(row, col)``); ``resolution`` in metres."""
    mask = np.asarray(mask, dtype=bool)
    if mask.ndim != 2:
        raise MapValueError(f"mask must be 2D, got shape {mask.shape}")
    rows, cols = np.nonzero(mask)
    index = np.full(mask.shape, -1, np.int32)
    index[rows, cols] = np.arange(len(rows), dtype=np.int32)
    h, w = mask.shape
    us, vs, ws = [], [], []
    for dr, dc, cost in ((0, 1, 1.0), (1, 0, 1.0), (1, 1, _SQRT2), (1, -1, _SQRT2)):
        # cells (r, c) and (r + dr, c + dc) both on the mask
        r0, r1 = 0, h - dr
        c0, c1 = max(0, -dc), w - max(0, dc)
        a = mask[r0:r1, c0:c1] & mask[r0 + dr:r1 + dr, c0 + dc:c1 + dc]
        if dr and dc:  # diagonal: both side cells must be walkable as well
            a &= mask[r0:r1, c0 + dc:c1 + dc] & mask[r0 + dr:r1 + dr, c0:c1]
        rr, cc = np.nonzero(a)
        rr += r0
        cc += c0
        us.append(index[rr, cc])
        vs.append(index[rr + dr, cc + dc])
        ws.append(np.full(len(rr), cost * resolution))
    edges = (np.concatenate(us), np.concatenate(vs), np.concatenate(ws))
    return RegionGraph(mask, index, np.stack([rows, cols], axis=1), edges, float(resolution))


def distance_fields(
    graph: RegionGraph,
    seeds: Sequence[tuple[np.ndarray, np.ndarray]],
    *,
    limit: float = np.inf,
    return_predecessors: bool = False,
) -> np.ndarray | tuple[np.ndarray, np.ndarray]:
    """Geodesic distance from each seed set to every node of ``graph``.

    Parameters
    ----------
    graph : RegionGraph
    seeds : sequence of ``(nodes, offsets)``
        For each field, the node numbers it starts from and the distance (metres) already
        travelled when standing on each of them (e.g. from a door centre to a cell).
    limit : float
        Stop searching beyond this distance (metres); farther nodes get ``inf``.

    return_predecessors : bool
        Also return, per field, each node's predecessor on its shortest path back to the
        seeds (-1 on a seed or an unreached node); see :func:`trace`.

    Returns
    -------
    (len(seeds), N) float64 array; ``inf`` where a node cannot be reached (and the
    ``(len(seeds), N)`` int32 predecessors when asked for).
    """
    n, k = graph.n, len(seeds)
    if k == 0:
        empty = np.zeros((0, n))
        return (empty, np.zeros((0, n), np.int32)) if return_predecessors else empty
    u, v, w = graph.edges
    # grid moves both ways; each virtual source only *into* its seeds, so that no search
    # can pass through another source's virtual node (a wormhole between its seeds)
    su, sv, sw = [u, v], [v, u], [w, w]
    for i, (nodes, offsets) in enumerate(seeds):
        nodes = np.asarray(nodes, dtype=np.int64)
        su.append(np.full(len(nodes), n + i))
        sv.append(nodes)
        sw.append(np.asarray(offsets, dtype=float) + _EPS)
    size = n + k
    matrix = csr_matrix(
        (np.concatenate(sw), (np.concatenate(su), np.concatenate(sv))), shape=(size, size)
    )
    if not return_predecessors:
        return dijkstra(matrix, directed=True, indices=np.arange(n, n + k), limit=limit)[:, :n]
    dist, pred = dijkstra(matrix, directed=True, indices=np.arange(n, n + k), limit=limit,
                          return_predecessors=True)
    pred = pred[:, :n].astype(np.int32)
    pred[pred >= n] = -1  # seeds hang off the virtual source
    return dist[:, :n], pred


def skip_links(pred: np.ndarray, steps: int) -> np.ndarray:
    """Predecessors ``steps`` links back: for each node of each field (``pred`` as
    :func:`distance_fields` returns it, ``(k, N)``), the node ``steps`` moves nearer the seeds,
    or -1 when the seeds are fewer moves away."""
    out = np.maximum(pred, -1)  # any negative (scipy marks unreached nodes -9999) as -1
    ext = np.concatenate([out, np.full(out.shape[:-1] + (1,), -1, out.dtype)], axis=-1)
    for _ in range(steps - 1):
        out = np.take_along_axis(ext, out, axis=-1)  # -1 picks the appended column: stays -1
    return out


def trace(pred: np.ndarray, node: int, *, jump: np.ndarray | None = None, stop: Callable[[int], bool] | None = None,
          first: int = 32) -> list[int]:
    """Nodes from ``node`` back along one field's predecessors to its seed (both included).

    With ``jump`` (that field's :func:`skip_links`) the path holds every k-th node, then the
    last few up to the seed one by one. ``stop(node) -> bool``, when given, is asked after
    ``first`` nodes and then at doubling intervals whether the rest of the way can be
    skipped; the path then ends at that node.
    """
    path = [int(node)]
    ask = first
    # ndarray.data is the array's memoryview: plain-int indexing, faster than ndarray.item
    for links in [pred.data] if jump is None else [jump.data, pred.data]:
        nxt = links[path[-1]]
        while nxt >= 0:
            path.append(nxt)
            if stop is not None and len(path) == ask:
                if stop(nxt):
                    return path
                ask *= 2
            nxt = links[nxt]
    return path


def distance_field_image(graph: RegionGraph, field: np.ndarray) -> np.ndarray:
    """A node-indexed field as an image of the mask's shape (``inf`` off the mask), float32."""
    out = np.full(graph.mask.shape, np.inf, np.float32)
    out[graph.cells[:, 0], graph.cells[:, 1]] = field
    return out
