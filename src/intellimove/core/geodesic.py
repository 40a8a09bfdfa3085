"""Geodesic (shortest walkable) distances on a grid, in metres.

Moves are 8-connected between cell centres: straight steps cost one cell size, diagonal
steps sqrt(2) cell sizes, and a diagonal step is allowed only when both cells it passes
between are walkable too (no squeezing between two obstacle corners). Search runs on the
cells of a boolean mask through :mod:`scipy.sparse.csgraph`.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Iterator, Sequence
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

    ``index[row, col]`` is the node number of a cell (int32), -1 off the mask; ``cells`` is the
    ``(N, 2)`` int32 array of ``(row, col)`` per node. The mask and the move edges are read off
    ``index`` when asked for (:attr:`mask`, :attr:`edges`): they are needed while fields are
    computed, not kept beside them.
    """

    index: np.ndarray
    cells: np.ndarray
    resolution: float

    @property
    def n(self) -> int:
        return len(self.cells)

    @property
    def mask(self) -> np.ndarray:
        """The walkable cells, ``(H, W)`` bool (made on each call)."""
        return self.index >= 0

    @property
    def edges(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """``(u, v, w)``: each undirected move once, node numbers (int32) and metres (float64)
        (made on each call)."""
        return _edges(self.mask, self.index, self.resolution)

    @property
    def nbytes(self) -> int:
        return int(self.index.nbytes + self.cells.nbytes)


def region_graph(mask: np.ndarray, resolution: float) -> RegionGraph:
    """Build the move graph of ``mask`` (2D bool, ``(row, col)``); ``resolution`` in metres."""
    mask = np.asarray(mask, dtype=bool)
    if mask.ndim != 2:
        raise MapValueError(f"mask must be 2D, got shape {mask.shape}")
    rows, cols = np.nonzero(mask)
    index = np.full(mask.shape, -1, np.int32)
    index[rows, cols] = np.arange(len(rows), dtype=np.int32)
    cells = np.stack([rows.astype(np.int32), cols.astype(np.int32)], axis=1)
    return RegionGraph(index, cells, float(resolution))


def _edges(mask: np.ndarray, index: np.ndarray, resolution: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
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
    return np.concatenate(us), np.concatenate(vs), np.concatenate(ws)


def _matrix(graph: RegionGraph, seeds: Sequence[tuple[np.ndarray, np.ndarray]]) -> csr_matrix:
    """The graph's moves both ways plus one virtual source per seed set (rows ``n + i``), each
    only *into* its seeds, so that no search can pass through another source's virtual node (a
    wormhole between its seeds)."""
    n, k = graph.n, len(seeds)
    u, v, w = graph.edges
    su, sv, sw = [u, v], [v, u], [w, w]
    for i, (nodes, offsets) in enumerate(seeds):
        nodes = np.asarray(nodes, dtype=np.int64)
        su.append(np.full(len(nodes), n + i))
        sv.append(nodes)
        sw.append(np.asarray(offsets, dtype=float) + _EPS)
    size = n + k
    return csr_matrix((np.concatenate(sw), (np.concatenate(su), np.concatenate(sv))), shape=(size, size))


#: Bytes of search output (float64 distances and int32 predecessors) one block of
#: :func:`field_blocks` may hold: a room of 10 M cells is searched a few sources at a time.
BLOCK_BYTES = 64 << 20


def field_blocks(
    graph: RegionGraph,
    seeds: Sequence[tuple[np.ndarray, np.ndarray]],
    *,
    limit: float = np.inf,
    return_predecessors: bool = False,
    block_bytes: int = BLOCK_BYTES,
) -> Iterator[tuple[int, np.ndarray, np.ndarray | None]]:
    """:func:`distance_fields` a few seed sets at a time: ``(first, dist, pred)`` per block,
    ``dist`` the float64 rows ``first, first + 1, ...`` and ``pred`` their int32 predecessors
    (``None`` unless asked for); each block's output holds at most ``block_bytes`` bytes."""
    n, k = graph.n, len(seeds)
    if k == 0:
        return
    matrix = _matrix(graph, seeds)
    per = max(1, int(block_bytes // max(1, n * (12 if return_predecessors else 8))))
    for first in range(0, k, per):
        idx = np.arange(n + first, n + min(k, first + per))
        if not return_predecessors:
            yield first, dijkstra(matrix, directed=True, indices=idx, limit=limit)[:, :n], None
            continue
        dist, pred = dijkstra(matrix, directed=True, indices=idx, limit=limit, return_predecessors=True)
        pred = pred[:, :n].astype(np.int32)
        pred[pred >= n] = -1  # seeds hang off the virtual source
        yield first, dist[:, :n], pred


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
    dist = np.zeros((k, n))
    pred = np.zeros((k, n), np.int32)
    for first, d, p in field_blocks(graph, seeds, limit=limit, return_predecessors=return_predecessors):
        dist[first:first + len(d)] = d
        if p is not None:
            pred[first:first + len(p)] = p
    return (dist, pred) if return_predecessors else dist


def steps_of(pred: np.ndarray) -> np.ndarray:
    """Predecessors (``(k, N)`` as :func:`distance_fields` returns them) as *steps*: the
    predecessor's node number minus the node's, 0 where there is none (a seed, an unreached
    node). int16 when every step fits (a room's window less than 32767 cells wide: a move
    reaches at most a row of cells away in node numbers), else int32; :func:`trace_steps`
    walks them."""
    nodes = np.arange(pred.shape[-1], dtype=np.int64)
    step = np.where(pred >= 0, pred.astype(np.int64) - nodes, 0)
    wide = step.size and max(-int(step.min()), int(step.max())) > np.iinfo(np.int16).max
    return step.astype(np.int32 if wide else np.int16)


def trace_steps(step: np.ndarray, node: int, *, open_: np.ndarray | None = None,
                stop: Callable[[int], bool] | None = None, first: int = 32) -> list[int]:
    """Nodes from ``node`` back along one field's :func:`steps_of` (a 1D row) to its seed (both
    included), with skips made on the way: where ``open_[node]`` (uint8 per node) is 2 the path
    moves 16 steps at once when the seeds are at least 16 moves away, where it is at least 1
    four steps when they are at least 4 away, else one; the last few up to the seed one by one
    (``tests/skiptables.py`` holds the predecessor and skip tables this walk replaced, and the
    tests check it keeps their nodes). ``stop(node) -> bool``, when given, is asked after
    ``first`` nodes and then at doubling intervals whether the rest of the way can be skipped;
    the path then ends at that node."""
    s = step.data
    path = [int(node)]
    ask = first
    cur = int(node)
    if open_ is None:
        d = s[cur]
        while d:
            cur += d
            path.append(cur)
            if stop is not None and len(path) == ask:
                if stop(cur):
                    return path
                ask *= 2
            d = s[cur]
        return path
    o = open_.data
    while True:
        c = o[cur]
        d = s[cur]
        if not d:
            return path
        nxt = cur + d
        if c:
            # moves 2-4 unchecked: a seed's step is 0, so a walk that reaches it stays there, and
            # the last move taken is 0 exactly when the seeds were fewer moves away
            p = nxt
            d = s[p]
            p += d
            d = s[p]
            p += d
            d = s[p]
            p += d
            if d:
                nxt = p
                if c == 2:  # 12 more, four at a time
                    for _ in range(3):
                        d = s[p]
                        p += d
                        d = s[p]
                        p += d
                        d = s[p]
                        p += d
                        d = s[p]
                        p += d
                        if not d:
                            break
                    else:
                        nxt = p
        cur = nxt
        path.append(cur)
        if stop is not None and len(path) == ask:
            if stop(cur):
                return path
            ask *= 2


def distance_field_image(graph: RegionGraph, field: np.ndarray) -> np.ndarray:
    """A node-indexed field as an image of the mask's shape (``inf`` off the mask), float32."""
    out = np.full(graph.index.shape, np.inf, np.float32)
    out[graph.cells[:, 0], graph.cells[:, 1]] = field
    return out
