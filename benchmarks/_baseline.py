"""The plain optimal grid search the planner is measured against.

One 8-connected Dijkstra (scipy.sparse.csgraph, the same move model as the planner: straight
steps 1 cell, diagonals sqrt(2), no corner cutting) over every walkable cell of the costmap,
from the start to all cells; the goal cost is the cheapest of the goal's reach cells plus the
step from there to the goal point. The graph is built once per map.
"""

from __future__ import annotations

import math

from scipy.sparse import csr_matrix
from scipy.sparse.csgraph import dijkstra

from intellimove.core.geodesic import region_graph


class GridBaseline:
    def __init__(self, costmap, room_labels):
        self.costmap = costmap
        self.graph = region_graph(costmap.traversable & (room_labels > 0), costmap.resolution)
        u, v, w = self.graph.edges
        n = self.graph.n
        self.matrix = csr_matrix((w, (u, v)), shape=(n, n))

    def node_at(self, x, y):
        r, c = self.costmap.world_to_cell(x, y)
        return int(self.graph.index[int(r), int(c)])

    def solve(self, start, goal_cells):
        """Cost (m) from map point ``start`` to the cheapest of ``goal_cells``: a list of
        ``(rows, cols, offsets)`` arrays, one per candidate goal; and the best candidate."""
        node = self.node_at(*start)
        if node < 0:
            return math.inf, -1
        dist = dijkstra(self.matrix, directed=False, indices=node)
        best, arg = math.inf, -1
        for k, (rows, cols, offsets) in enumerate(goal_cells):
            idx = self.graph.index[rows, cols]
            ok = idx >= 0
            if ok.any():
                d = float((dist[idx[ok]] + offsets[ok]).min())
                if d < best:
                    best, arg = d, k
        return best, arg
