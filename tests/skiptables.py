"""The predecessor and skip tables the navigation graph kept before issue 28, as the tests'
reference: ``trace_steps`` (steps walked, skips made on the way) must keep exactly the nodes
``trace`` keeps on these tables."""

from __future__ import annotations

import math
from collections.abc import Callable

import numpy as np

from intellimove.core.grid import distance_to_zero
from intellimove.graph.navgraph import TRACE_STRIDES

_SQRT2 = math.sqrt(2.0)


def preds_of(step: np.ndarray) -> np.ndarray:
    """The predecessors (-1 for none) of :func:`steps_of`'s steps, int32."""
    nodes = np.arange(step.shape[-1], dtype=np.int32)
    return np.where(step != 0, step.astype(np.int32) + nodes, -1).astype(np.int32)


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


def skip_table(space, pred: np.ndarray) -> np.ndarray:
    """The ``jump`` links of one room's fields: the longest of :data:`TRACE_STRIDES` moves
    back (:func:`~intellimove.core.geodesic.skip_links`) for which every cell within
    ``stride * sqrt(2) + 1`` cells of the node is walkable room, so the straight chord to where
    it jumps touches only walkable cells; one move back (``pred``) where none is, or where
    the seeds are nearer than the stride."""
    mask = space.graph.mask.astype(np.uint8)
    clearance = distance_to_zero(mask, border_is_zero=True)
    cells = space.graph.cells
    clearance = clearance[cells[:, 0], cells[:, 1]]
    jump, links, moves = pred, pred, 1
    for stride in TRACE_STRIDES:
        links = skip_links(links, stride // moves)  # `stride` moves back: links of `moves` moves, composed
        moves = stride
        jump = np.where((clearance > stride * _SQRT2 + 1.0)[None, :] & (links >= 0), links, jump)
    return jump


def tables(rf) -> tuple[np.ndarray, np.ndarray]:
    """``(pred, jump)`` of a room field: its predecessors and skip links as whole tables."""
    pred = preds_of(rf.step)
    return pred, skip_table(rf.space, pred)
